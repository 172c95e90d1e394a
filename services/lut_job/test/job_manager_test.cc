// JobManager with fake shard workers (/bin/sh scripts given as the worker command) and the real
// ilotctl: a failing shard stops and reaps the others, cancellation and destruction reap every
// worker, a spawn failure leaks no descriptor, an uncreatable job directory is an error (not an
// exception), and the runner threads are bounded.
#include "job_manager.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <limits>

namespace ilot::lutjob {
namespace {

namespace fs = std::filesystem;

// A fresh directory for one test's cache (below gtest's temporary directory).
std::string CacheDir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("ilot_jobmgr_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// True when this process has no child at all, running or zombie.
bool NoChildren() {
  int raw = 0;
  return ::waitpid(-1, &raw, WNOHANG) < 0 && errno == ECHILD;
}

int CountThreads() {
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator("/proc/self/task")) ++n;
  return n;
}

// A worker command running `script` with the shard's arguments as "$@" (its $1 is "lut").
std::vector<std::string> FakeWorker(const std::string& script) {
  return {"/bin/sh", "-c", script, "fake-worker"};
}

// Reports some progress, then waits to be stopped.
const char* kSleeper = "echo progress 1 100; exec /bin/sleep 60";

JobManagerOptions Options(const std::string& cache, std::vector<std::string> worker) {
  JobManagerOptions o;
  o.cache_dir = cache;
  o.worker = std::move(worker);
  return o;
}

// A small SCARA build; `x0` moves the grid so that every value is a different job.
BuildRequest ScaraRequest(double x0 = -0.6, int shards = 2) {
  BuildRequest r;
  std::ifstream robot("robots/abb-irb910sc-2d.yaml");
  r.robot_yaml.assign(std::istreambuf_iterator<char>(robot), {});
  grid::WorkspaceGrid g;
  g.origin_0 = Eigen::Vector3d(x0, -0.6, -0.2);
  g.cell_m = 0.1;
  g.dims = {12, 12, 4};
  r.grid = g;
  r.shards = shards;
  return r;
}

// Waits (without a time limit of its own: CTest's timeout bounds it) until the job ends.
JobSnapshot WaitEnded(const JobManager& dut, const std::string& id) {
  uint64_t seen = 0;
  for (;;) {
    auto s = dut.WaitChange(id, seen, std::chrono::seconds(1));
    EXPECT_TRUE(s.ok()) << s.status();
    if (!s.ok()) return {};
    if (s->state == JobState::kDone || s->state == JobState::kFailed) return *s;
    seen = s->version;
  }
}

// Waits until the job reports progress (every shard is then started).
void WaitStarted(const JobManager& dut, const std::string& id) {
  uint64_t seen = 0;
  for (;;) {
    auto s = dut.WaitChange(id, seen, std::chrono::seconds(1));
    ASSERT_TRUE(s.ok()) << s.status();
    if (s->cells_done > 0 || s->state != JobState::kRunning) return;
    seen = s->version;
  }
}

TEST(JobManager, FailingShardStopsAndReapsEveryOtherShard) {
  auto dut = JobManager::Create(Options(
      CacheDir("fail"),
      FakeWorker(
          R"(case "$*" in *"--shard 0/3"*) echo boom >&2; exit 3;; esac; exec /bin/sleep 60)")));
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto sub = (*dut)->Submit(ScaraRequest(-0.6, 3));
  ASSERT_TRUE(sub.ok()) << sub.status();
  const JobSnapshot end = WaitEnded(**dut, sub->job_id);
  EXPECT_EQ(end.state, JobState::kFailed);
  EXPECT_EQ(end.error, "shard 0/3 failed (exit 3): boom");
  EXPECT_TRUE(NoChildren()) << "the sleeping shards 1 and 2 must be stopped and reaped";
  EXPECT_EQ((*dut)->running_jobs(), 0);
  EXPECT_EQ((*dut)->builds_failed(), 1u);
}

TEST(JobManager, CancelStopsAndReapsTheWorkersAndClosesTheirPipes) {
  const std::string cache = CacheDir("cancel");
  auto dut = JobManager::Create(Options(cache, FakeWorker(kSleeper)));
  ASSERT_TRUE(dut.ok()) << dut.status();
  const int fds = util::CountOpenFds();
  auto sub = (*dut)->Submit(ScaraRequest());
  ASSERT_TRUE(sub.ok()) << sub.status();
  WaitStarted(**dut, sub->job_id);
  // An identical request joins the running job.
  auto again = (*dut)->Submit(ScaraRequest());
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->joined);
  EXPECT_EQ(again->job_id, sub->job_id);

  ASSERT_TRUE((*dut)->Cancel(sub->job_id).ok());
  const JobSnapshot end = WaitEnded(**dut, sub->job_id);
  EXPECT_EQ(end.state, JobState::kFailed);
  EXPECT_EQ(end.error, "cancelled");
  EXPECT_TRUE(NoChildren());
  EXPECT_EQ(util::CountOpenFds(), fds);
  // An ended job has no workers left to signal.
  EXPECT_EQ((*dut)->Cancel(sub->job_id).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ((*dut)->Cancel("job-99").code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(fs::exists(cache + "/jobs/" + sub->job_id));
}

TEST(JobManager, CancelOfAQueuedJobNeverStartsIt) {
  auto o = Options(CacheDir("queued"), FakeWorker(kSleeper));
  o.max_running_jobs = 1;
  auto dut = JobManager::Create(std::move(o));
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto first = (*dut)->Submit(ScaraRequest(-0.6));
  auto second = (*dut)->Submit(ScaraRequest(-0.5));
  ASSERT_TRUE(first.ok() && second.ok());
  WaitStarted(**dut, first->job_id);
  ASSERT_TRUE((*dut)->Cancel(second->job_id).ok());
  const JobSnapshot end = WaitEnded(**dut, second->job_id);
  EXPECT_EQ(end.error, "cancelled");
  EXPECT_EQ(end.cells_done, 0u);
  EXPECT_EQ((*dut)->Get(first->job_id)->state, JobState::kRunning);
  ASSERT_TRUE((*dut)->Cancel(first->job_id).ok());
  EXPECT_EQ(WaitEnded(**dut, first->job_id).error, "cancelled");
  EXPECT_TRUE(NoChildren());
}

TEST(JobManager, DestructionStopsAndReapsRunningWorkersAndJoinsItsThreads) {
  const int threads = CountThreads();
  const int fds = util::CountOpenFds();
  {
    auto o = Options(CacheDir("destroy"), FakeWorker(kSleeper));
    o.max_running_jobs = 1;
    auto dut = JobManager::Create(std::move(o));
    ASSERT_TRUE(dut.ok()) << dut.status();
    auto running = (*dut)->Submit(ScaraRequest(-0.6, 4));
    auto queued = (*dut)->Submit(ScaraRequest(-0.5, 4));
    ASSERT_TRUE(running.ok() && queued.ok());
    WaitStarted(**dut, running->job_id);
  }
  EXPECT_TRUE(NoChildren());
  EXPECT_EQ(util::CountOpenFds(), fds);
  EXPECT_EQ(CountThreads(), threads);
}

TEST(JobManager, DestructionAfterWorkersEndedSignalsNothingAndDoesNotHang) {
  auto dut = JobManager::Create(Options(CacheDir("ended"), FakeWorker("exit 1")));
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto sub = (*dut)->Submit(ScaraRequest());
  ASSERT_TRUE(sub.ok());
  EXPECT_EQ(WaitEnded(**dut, sub->job_id).error.rfind("shard 0/2 failed (exit 1)", 0), 0u);
  EXPECT_TRUE(NoChildren());
  dut->reset();
  EXPECT_TRUE(NoChildren());
}

TEST(JobManager, SpawnFailureMidLoopStopsTheStartedShardsAndLeaksNoDescriptor) {
  auto o = Options(CacheDir("spawnfail"), FakeWorker(kSleeper));
  int calls = 0;
  o.spawn = [&calls](const std::vector<std::string>& argv,
                     const util::SpawnOptions& so) -> absl::StatusOr<util::Subprocess> {
    if (++calls == 2) return absl::ResourceExhaustedError("injected: no more processes");
    return util::Subprocess::Spawn(argv, so);
  };
  auto dut = JobManager::Create(std::move(o));
  ASSERT_TRUE(dut.ok()) << dut.status();
  const int fds = util::CountOpenFds();
  auto sub = (*dut)->Submit(ScaraRequest(-0.6, 3));
  ASSERT_TRUE(sub.ok());
  const JobSnapshot end = WaitEnded(**dut, sub->job_id);
  EXPECT_EQ(end.state, JobState::kFailed);
  EXPECT_EQ(end.error, "shard 1/3: injected: no more processes");
  EXPECT_EQ(calls, 2);  // shard 2 is never tried
  EXPECT_TRUE(NoChildren()) << "shard 0 must be stopped and reaped";
  EXPECT_EQ(util::CountOpenFds(), fds);
}

TEST(JobManager, AWorkerThatCannotBeExecutedFailsTheJobCleanly) {
  auto dut = JobManager::Create(Options(CacheDir("noexec"), {"/nonexistent/ilotctl"}));
  ASSERT_TRUE(dut.ok()) << dut.status();
  const int fds = util::CountOpenFds();
  auto sub = (*dut)->Submit(ScaraRequest());
  ASSERT_TRUE(sub.ok());
  const JobSnapshot end = WaitEnded(**dut, sub->job_id);
  EXPECT_EQ(end.state, JobState::kFailed);
  EXPECT_NE(end.error.find("shard 0/2: spawn /nonexistent/ilotctl"), std::string::npos)
      << end.error;
  EXPECT_TRUE(NoChildren());
  EXPECT_EQ(util::CountOpenFds(), fds);
}

TEST(JobManager, UncreatableJobDirectoryIsAnErrorNotAnException) {
  const std::string cache = CacheDir("nodir");
  auto dut = JobManager::Create(Options(cache, FakeWorker("exit 0")));
  ASSERT_TRUE(dut.ok()) << dut.status();
  // <cache>/jobs becomes a regular file: no job directory can be made below it.
  fs::remove_all(cache + "/jobs");
  std::ofstream(cache + "/jobs") << "not a directory";
  auto sub = (*dut)->Submit(ScaraRequest());
  ASSERT_FALSE(sub.ok());
  EXPECT_EQ(sub.status().code(), absl::StatusCode::kInternal);
  const std::string id = "job-" + std::to_string((*dut)->epoch()) + "-1";
  EXPECT_NE(sub.status().message().find("cannot create " + cache + "/jobs/" + id),
            std::string::npos)
      << sub.status();
  // The reserved job is failed (a concurrent identical request may have joined it) and the
  // hash is free again.
  EXPECT_EQ((*dut)->Get(id)->state, JobState::kFailed);
  EXPECT_EQ((*dut)->running_jobs(), 0);
}

TEST(JobManager, UncreatableCacheDirectoryIsAnError) {
  const std::string file = CacheDir("cachefile") + "/file";
  std::ofstream(file) << "x";
  auto dut = JobManager::Create(Options(file + "/cache", FakeWorker("exit 0")));
  ASSERT_FALSE(dut.ok());
  EXPECT_EQ(dut.status().code(), absl::StatusCode::kInternal);
  EXPECT_NE(dut.status().message().find(file + "/cache/jobs"), std::string::npos) << dut.status();
  EXPECT_EQ(JobManager::Create(Options("", FakeWorker("exit 0"))).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(JobManager::Create(Options(CacheDir("noworker"), {})).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto o = Options(CacheDir("zero"), FakeWorker("exit 0"));
  o.max_running_jobs = 0;
  EXPECT_EQ(JobManager::Create(std::move(o)).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(JobManager, RunnerThreadsAreBoundedWhateverTheNumberOfJobs) {
  const int before = CountThreads();
  auto o = Options(CacheDir("threads"), FakeWorker("exit 1"));
  o.max_running_jobs = 2;
  auto dut = JobManager::Create(std::move(o));
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_EQ(CountThreads(), before + 2);
  std::vector<std::string> ids;
  for (int i = 0; i < 8; ++i) {
    auto sub = (*dut)->Submit(ScaraRequest(-0.6 + 0.01 * i));
    ASSERT_TRUE(sub.ok()) << sub.status();
    EXPECT_FALSE(sub->joined);
    ids.push_back(sub->job_id);
  }
  for (const auto& id : ids) EXPECT_EQ(WaitEnded(**dut, id).state, JobState::kFailed);
  EXPECT_EQ(CountThreads(), before + 2);
  EXPECT_EQ((*dut)->builds_failed(), 8u);
  dut->reset();
  EXPECT_EQ(CountThreads(), before);
  EXPECT_TRUE(NoChildren());
}

TEST(JobManager, BuildsWithTheRealWorkerAndServesTheCacheAfterwards) {
  const std::string cache = CacheDir("real");
  auto dut = JobManager::Create(Options(cache, {std::string(ILOT_BIN_DIR) + "/ilotctl"}));
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto sub = (*dut)->Submit(ScaraRequest());
  ASSERT_TRUE(sub.ok()) << sub.status();
  EXPECT_FALSE(sub->cached);
  const JobSnapshot end = WaitEnded(**dut, sub->job_id);
  ASSERT_EQ(end.state, JobState::kDone) << end.error;
  ASSERT_TRUE(end.lut.has_value());
  EXPECT_EQ(end.lut->content_hash, sub->content_hash);
  EXPECT_EQ(end.cells_done, 12u * 12u * 4u);
  EXPECT_TRUE(fs::exists(cache + "/" + sub->content_hash + ".lut"));
  EXPECT_FALSE(fs::exists(cache + "/jobs/" + sub->job_id));
  EXPECT_TRUE(NoChildren());
  auto hit = (*dut)->Submit(ScaraRequest());
  ASSERT_TRUE(hit.ok());
  EXPECT_TRUE(hit->cached);
  EXPECT_EQ((*dut)->Get(hit->job_id)->state, JobState::kDone);
  EXPECT_EQ((*dut)->builds_done(), 1u);
  EXPECT_EQ((*dut)->cache_hits(), 1u);
  EXPECT_TRUE((*dut)->Lookup(sub->content_hash).ok());
}

// What cannot be built within the budgets is refused before anything runs, naming the field:
// a 100000^3 grid, a grid or a build over the budgets, NaN/inf grids, robot files with limits
// of +-1e300 deg or a step of 1e-300 (which collapsed a 280 deg axis into one cell).
TEST(JobManager, RequestsOverTheBudgetsOrWithBadNumbersAreRefused) {
  const std::string cache = CacheDir("budget");
  JobManagerOptions o = Options(cache, FakeWorker("exit 0"));
  o.max_build_work = 1e8;
  auto dut = JobManager::Create(o);
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto refused = [&](const BuildRequest& r, const std::string& want) {
    auto sub = (*dut)->Submit(r);
    ASSERT_FALSE(sub.ok()) << want;
    EXPECT_EQ(sub.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(sub.status().message().find(want), std::string::npos) << sub.status();
  };
  BuildRequest r = ScaraRequest();
  r.grid->dims = {100000, 100000, 100000};
  refused(r, "grid: grid dims must be integers in 1..1024");
  r = ScaraRequest();
  r.grid->dims = {256, 256, 256};  // 16.8e6 cells, each dim in range
  refused(r, "grid: 256x256x256 = 16777216 cells, over the budget of 16000000 cells");
  r = ScaraRequest();
  r.grid->dims = {100, 100, 40};  // 4e5 cells x 21000 C-cells = 8.4e9 > 1e8
  refused(r, "over the build budget");
  r = ScaraRequest();
  r.grid->origin_0.y() = std::numeric_limits<double>::quiet_NaN();
  refused(r, "grid: grid origin must be finite");
  r = ScaraRequest();
  r.grid->cell_m = std::numeric_limits<double>::infinity();
  refused(r, "grid: grid cell must be > 0, got inf");
  r = ScaraRequest();
  r.grid->cell_m = -0.1;
  refused(r, "grid: grid cell must be > 0, got -0.1");
  r = ScaraRequest();
  r.grid->cell_m = 1e-9;
  refused(r, "grid: grid cell 1e-09 m is outside [0.001, 1] m");
  r = ScaraRequest();
  const auto at = r.robot_yaml.find("min_deg: -140");
  ASSERT_NE(at, std::string::npos);
  r.robot_yaml.replace(at, std::string("min_deg: -140").size(), "min_deg: -1e300");
  refused(r, "joints[0].min_deg: -1e+300 deg is outside [-720, 720] deg");
  r = ScaraRequest();
  const auto step = r.robot_yaml.find("step: [2, 2]");
  ASSERT_NE(step, std::string::npos);
  r.robot_yaml.replace(step, std::string("step: [2, 2]").size(), "step: [1e-300, 2]");
  refused(r, "cspace.step[0]: step 1e-300 deg is outside");
  // The same request within the budgets is taken.
  EXPECT_TRUE((*dut)->Submit(ScaraRequest()).ok());
}

// Job ids carry the manager's epoch, counted up in the cache at every start: after a restart
// an old id names no job instead of another one.
TEST(JobManager, JobIdsAreUniqueAcrossRestarts) {
  const std::string cache = CacheDir("epoch");
  std::string first;
  uint64_t epoch = 0;
  {
    auto dut = JobManager::Create(Options(cache, FakeWorker("exit 0")));
    ASSERT_TRUE(dut.ok()) << dut.status();
    epoch = (*dut)->epoch();
    EXPECT_GT(epoch, 1'700'000'000u);  // a new cache: the unix seconds
    auto sub = (*dut)->Submit(ScaraRequest(-0.6));
    ASSERT_TRUE(sub.ok()) << sub.status();
    first = sub->job_id;
    EXPECT_EQ(first, "job-" + std::to_string(epoch) + "-1");
  }
  auto dut = JobManager::Create(Options(cache, FakeWorker("exit 0")));
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_EQ((*dut)->epoch(), epoch + 1);
  auto sub = (*dut)->Submit(ScaraRequest(-0.5));
  ASSERT_TRUE(sub.ok()) << sub.status();
  EXPECT_EQ(sub->job_id, "job-" + std::to_string(epoch + 1) + "-1");
  EXPECT_NE(sub->job_id, first);
  EXPECT_EQ((*dut)->Get(first).status().code(), absl::StatusCode::kNotFound);
  // A damaged epoch file falls back to the clock (not to 1, which earlier runs used).
  std::ofstream(cache + "/epoch") << "garbage";
  auto again = JobManager::Create(Options(cache, FakeWorker("exit 0")));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_GT((*again)->epoch(), 1'700'000'000u);
}

// A cache hit verifies the file: a flipped body byte or a LUT of another request copied under
// this hash is quarantined (moved to <cache>/quarantine) and rebuilt, never served.
TEST(JobManager, ACacheHitVerifiesTheFileAndQuarantinesABadOne) {
  const std::string cache = CacheDir("verify");
  auto dut = JobManager::Create(Options(cache, {std::string(ILOT_BIN_DIR) + "/ilotctl"}));
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto build = [&](const BuildRequest& r) {
    auto sub = (*dut)->Submit(r);
    EXPECT_TRUE(sub.ok()) << sub.status();
    if (!sub.ok()) return SubmitResult{};
    if (!sub->cached) {
      EXPECT_EQ(WaitEnded(**dut, sub->job_id).state, JobState::kDone);
    }
    return *sub;
  };
  const SubmitResult a = build(ScaraRequest(-0.6));
  const SubmitResult b = build(ScaraRequest(-0.5));
  ASSERT_FALSE(a.cached);
  const std::string path_a = cache + "/" + a.content_hash + ".lut";
  const std::string path_b = cache + "/" + b.content_hash + ".lut";
  ASSERT_TRUE(build(ScaraRequest(-0.6)).cached);  // a good file is a hit
  // One bit flipped in the body.
  {
    std::fstream f(path_a, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(520);
    const char c = static_cast<char>(f.get());
    f.seekp(520);
    f.put(static_cast<char>(c ^ 0x01));
  }
  const SubmitResult flipped = build(ScaraRequest(-0.6));
  EXPECT_FALSE(flipped.cached);
  EXPECT_EQ((*dut)->quarantined(), 1u);
  ASSERT_TRUE(build(ScaraRequest(-0.6)).cached);  // rebuilt, and good again
  // Another request's LUT under this hash.
  fs::copy_file(path_b, path_a, fs::copy_options::overwrite_existing);
  const SubmitResult swapped = build(ScaraRequest(-0.6));
  EXPECT_FALSE(swapped.cached);
  EXPECT_EQ((*dut)->quarantined(), 2u);
  int in_quarantine = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(cache + "/quarantine"))
    in_quarantine += e.path().extension() != ".json" ? 1 : 0;
  EXPECT_EQ(in_quarantine, 2);
  auto served = (*dut)->Lookup(a.content_hash);
  ASSERT_TRUE(served.ok()) << served.status();
  EXPECT_EQ(served->content_hash, a.content_hash);
  EXPECT_TRUE(NoChildren());
}

}  // namespace
}  // namespace ilot::lutjob
