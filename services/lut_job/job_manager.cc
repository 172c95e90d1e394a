#include "job_manager.h"

#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/lut/lut_request.h"
#include "ilot/util/atomic_file.h"
#include "ilot/util/text_file.h"

namespace ilot::lutjob {
namespace fs = std::filesystem;

struct JobManager::Job {
  JobSnapshot snap;
  std::vector<std::string> worker_args;  // the worker command and its arguments but the shard's
  int shards = 1;
  bool cancel = false;   // guarded by mu_
  util::UniqueFd wake;   // guarded by mu_; readable once the job must stop (while it runs)
  int64_t start_ns = 0;  // options_.clock->MonotonicNs() when a runner took it
};

namespace {

absl::Status WriteText(const std::string& path, const std::string& text) {
  util::AtomicFileWriter w(path);
  w.Write(text.data(), text.size());
  return w.Commit();
}

std::string Tail(const std::string& path, size_t n) {
  std::string s = util::ReadTextFile(path).value_or("");
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s.size() > n ? s.substr(s.size() - n) : s;
}

// One shard worker of a running job.
struct Shard {
  util::Subprocess proc;
  std::string err_path;
  std::string partial;  // stdout bytes after the last newline
  uint64_t done = 0;    // cells reported by its last "progress <done> <total>" line
};

// Reads what `shard`'s stdout pipe holds; closes the pipe at end of file.
void ReadProgress(Shard& shard) {
  char buf[4096];
  const ssize_t n = ::read(shard.proc.stdout_fd(), buf, sizeof buf);
  if (n <= 0) {
    if (n == 0 || (errno != EINTR && errno != EAGAIN)) shard.proc.CloseStdout();
    return;
  }
  shard.partial.append(buf, static_cast<size_t>(n));
  size_t nl;
  while ((nl = shard.partial.find('\n')) != std::string::npos) {
    const std::string line = shard.partial.substr(0, nl);
    shard.partial.erase(0, nl + 1);
    unsigned long long d = 0, t = 0;
    if (std::sscanf(line.c_str(), "progress %llu %llu", &d, &t) == 2) shard.done = d;
  }
}

}  // namespace

absl::StatusOr<std::unique_ptr<JobManager>> JobManager::Create(JobManagerOptions options) {
  if (options.cache_dir.empty()) return absl::InvalidArgumentError("cache_dir is empty");
  if (options.worker.empty() || options.worker[0].empty()) {
    return absl::InvalidArgumentError("worker command is empty");
  }
  if (options.max_running_jobs < 1 || options.max_running_jobs > 16) {
    return absl::InvalidArgumentError("max_running_jobs must be 1..16");
  }
  if (options.kill_grace.count() < 0) return absl::InvalidArgumentError("kill_grace < 0");
  if (options.clock == nullptr) return absl::InvalidArgumentError("clock is null");
  std::error_code ec;
  fs::create_directories(options.cache_dir + "/jobs", ec);
  if (ec) {
    return absl::InternalError(
        absl::StrCat("cannot create cache directory ", options.cache_dir, "/jobs: ", ec.message()));
  }
  if (!options.spawn) options.spawn = &util::Subprocess::Spawn;
  // The epoch: one more than the last start's; without a readable one (a new cache, a damaged
  // file) the clock's unix seconds, larger than any count of restarts.
  const std::string epoch_path = options.cache_dir + "/epoch";
  uint64_t epoch =
      static_cast<uint64_t>(std::max<int64_t>(1, options.clock->UnixNs() / 1'000'000'000));
  if (absl::StatusOr<std::string> text = util::ReadTextFile(epoch_path); text.ok()) {
    uint64_t last = 0;
    if (absl::SimpleAtoi(absl::StripAsciiWhitespace(*text), &last) && last < (uint64_t{1} << 62))
      epoch = last + 1;
  }
  if (auto st = WriteText(epoch_path, absl::StrCat(epoch, "\n")); !st.ok()) {
    return absl::InternalError(absl::StrCat("cannot write ", epoch_path, ": ", st.message()));
  }
  return std::unique_ptr<JobManager>(new JobManager(std::move(options), epoch));
}

JobManager::JobManager(JobManagerOptions options, uint64_t epoch)
    : options_(std::move(options)), cache_dir_(options_.cache_dir), epoch_(epoch) {
  util::RemoveStaleTempFiles(cache_dir_);
  // Shards of builds that a crash interrupted are never resumed: remove them.
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(cache_dir_ + "/jobs", ec))
    fs::remove_all(e.path(), ec);
  for (int i = 0; i < options_.max_running_jobs; ++i)
    runners_.emplace_back([this] { RunnerLoop(); });
}

JobManager::~JobManager() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    for (auto& job : queue_) Fail(*job, "service stopping", BuildOutcome::kCancelled);
    queue_.clear();
    for (auto& [id, job] : jobs_) {
      job->cancel = true;
      if (job->wake.valid()) (void)::eventfd_write(job->wake.get(), 1);
    }
  }
  cv_.notify_all();
  for (auto& t : runners_) t.join();
}

void JobManager::Fail(Job& job, const std::string& why, BuildOutcome outcome) {
  job.snap.state = JobState::kFailed;
  job.snap.error = why;
  ++job.snap.version;
  running_by_hash_.erase(job.snap.content_hash);
  builds_failed_.fetch_add(1);
  if (options_.on_build_end) options_.on_build_end(outcome);
  cv_.notify_all();
}

absl::StatusOr<SubmitResult> JobManager::Submit(const BuildRequest& req) {
  if (req.robot_yaml.empty()) return absl::InvalidArgumentError("robot_yaml is empty");
  auto robot = robot::RobotModel::Parse(req.robot_yaml, "request.robot_yaml");
  if (!robot.ok()) return robot.status();
  for (size_t i = 0; i < req.part_yaml.size(); ++i) {
    auto part = robot::Part::Parse(req.part_yaml[i], absl::StrCat("request.part_yaml[", i, "]"));
    if (!part.ok()) return part.status();
    if (auto st = robot->Attach(*part); !st.ok()) return st;
  }
  if (!req.bodies.robot && req.part_yaml.empty()) {
    return absl::InvalidArgumentError("bodies=PARTS needs at least one part");
  }
  grid::WorkspaceGrid g;
  if (req.grid) {
    g = *req.grid;
  } else if (robot->reference_grid()) {
    g = *robot->reference_grid();
  } else {
    return absl::InvalidArgumentError("no grid given and the robot file has no reference_grid");
  }
  if (auto st = grid::Validate(g); !st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("grid: ", st.message()));
  }
  const auto wcells = static_cast<uint64_t>(g.Cells());
  if (wcells > options_.max_workspace_cells) {
    return absl::InvalidArgumentError(
        absl::StrCat("grid: ", g.dims[0], "x", g.dims[1], "x", g.dims[2], " = ", wcells,
                     " cells, over the budget of ", options_.max_workspace_cells, " cells"));
  }
  const double work = static_cast<double>(wcells) * static_cast<double>(robot->CSpaceCells());
  if (!(work <= options_.max_build_work)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "grid x C-space: %d workspace cells x %d C-space cells = %.3g, over the build budget "
        "of %.3g (a coarser grid or C-space step)",
        wcells, robot->CSpaceCells(), work, options_.max_build_work));
  }
  if (req.shards < 1 || req.shards > 64) return absl::InvalidArgumentError("shards must be 1..64");
  const std::string hash = lut::ContentHashHex(*robot, g, req.bodies);

  // Reserve the hash (identical requests join this job), then check the cache and write the
  // job's files without holding mu_.
  auto job = std::make_shared<Job>();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return absl::UnavailableError("service stopping");
    if (auto it = running_by_hash_.find(hash); it != running_by_hash_.end()) {
      return SubmitResult{it->second, hash, false, true};
    }
    job->snap.id = absl::StrCat("job-", epoch_, "-", next_id_.fetch_add(1));
    job->snap.content_hash = hash;
    job->snap.cells_total = static_cast<uint64_t>(g.Cells());
    jobs_[job->snap.id] = job;
    running_by_hash_[hash] = job->snap.id;
  }
  const std::string& id = job->snap.id;
  std::error_code ec;
  if (fs::exists(LutPath(hash), ec)) {
    // Every hit is verified (checksums, the hash its name says); a bad file is moved aside.
    auto summary = Summarise(LutPath(hash), hash, /*verify_body=*/true);
    if (!summary.ok()) Quarantine(hash, summary.status());
    if (summary.ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      job->snap.state = JobState::kDone;
      job->snap.lut = *summary;
      job->snap.cells_done = job->snap.cells_total = static_cast<uint64_t>(summary->grid.Cells());
      job->snap.version = 1;
      running_by_hash_.erase(hash);
      cache_hits_.fetch_add(1);
      cv_.notify_all();
      return SubmitResult{id, hash, true, false};
    }
    // A cached file that failed verification is rebuilt.
  }
  auto fail = [&](const absl::Status& st) {
    fs::remove_all(JobDir(id), ec);
    std::lock_guard<std::mutex> lock(mu_);
    Fail(*job, std::string(st.message()));
    return st;
  };
  const std::string dir = JobDir(id);
  fs::create_directories(dir, ec);
  if (ec) return fail(absl::InternalError(absl::StrCat("cannot create ", dir, ": ", ec.message())));
  std::vector<std::string> args = options_.worker;
  args.insert(args.end(), {"lut", "build", "--robot", dir + "/robot.yaml", "--grid",
                           grid::FormatGrid(g), "--threads", "1", "--progress-lines"});
  if (auto st = WriteText(dir + "/robot.yaml", req.robot_yaml); !st.ok()) return fail(st);
  for (size_t i = 0; i < req.part_yaml.size(); ++i) {
    const std::string p = absl::StrCat(dir, "/part", i, ".yaml");
    if (auto st = WriteText(p, req.part_yaml[i]); !st.ok()) return fail(st);
    args.insert(args.end(), {"--tool", p});
  }
  args.insert(args.end(),
              {"--bodies", !req.bodies.parts ? "robot" : (!req.bodies.robot ? "parts" : "all")});
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) {
      Fail(*job, "service stopping", BuildOutcome::kCancelled);
      return absl::UnavailableError("service stopping");
    }
    job->worker_args = std::move(args);
    job->shards = req.shards;
    if (job->cancel) {
      Fail(*job, "cancelled", BuildOutcome::kCancelled);
    } else {
      queue_.push_back(job);
    }
  }
  cv_.notify_all();
  return SubmitResult{id, hash, false, false};
}

absl::Status JobManager::Cancel(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return absl::NotFoundError(absl::StrCat("no job '", job_id, "'"));
  Job& job = *it->second;
  if (job.snap.state == JobState::kDone || job.snap.state == JobState::kFailed) {
    return absl::FailedPreconditionError(absl::StrCat("job '", job_id, "' has ended"));
  }
  job.cancel = true;
  if (auto q = std::find(queue_.begin(), queue_.end(), it->second); q != queue_.end()) {
    queue_.erase(q);
    Fail(job, "cancelled", BuildOutcome::kCancelled);
    std::error_code ec;
    fs::remove_all(JobDir(job_id), ec);
  } else if (job.wake.valid()) {
    (void)::eventfd_write(job.wake.get(), 1);
  }
  return absl::OkStatus();
}

void JobManager::RunnerLoop() {
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = queue_.front();
      queue_.pop_front();
      job->start_ns = options_.clock->MonotonicNs();
    }
    Run(job);
  }
}

void JobManager::Run(const std::shared_ptr<Job>& job) {
  const std::string dir = JobDir(job->snap.id);
  std::vector<std::string> shard_paths;
  for (int i = 0; i < job->shards; ++i)
    shard_paths.push_back(absl::StrCat(dir, "/shard-", i, ".lut"));
  const absl::Status shards_status = RunShards(*job, shard_paths);
  std::error_code ec;
  auto fail = [&](const absl::Status& st) {
    fs::remove_all(dir, ec);
    std::lock_guard<std::mutex> lock(mu_);
    Fail(*job, std::string(st.message()),
         absl::IsCancelled(st) ? BuildOutcome::kCancelled : BuildOutcome::kFailed);
  };
  if (!shards_status.ok()) return fail(shards_status);
  {
    std::lock_guard<std::mutex> lock(mu_);
    job->snap.state = JobState::kMerging;
    ++job->snap.version;
    cv_.notify_all();
  }
  const std::string out = LutPath(job->snap.content_hash);
  if (auto st = lut::MergeLutShards(shard_paths, out); !st.ok()) return fail(st);
  lut::BuildStats stats;
  stats.seconds = options_.clock->MsSince(job->start_ns) * 1e-3;
  stats.threads = job->shards;
  if (auto st = lut::WriteSideFile(out, stats); !st.ok()) return fail(st);
  fs::remove_all(dir, ec);
  auto summary = Summarise(out, job->snap.content_hash, /*verify_body=*/true);
  if (!summary.ok()) return fail(summary.status());
  std::lock_guard<std::mutex> lock(mu_);
  job->snap.state = JobState::kDone;
  job->snap.lut = *summary;
  job->snap.cells_done = job->snap.cells_total;
  job->snap.eta_seconds = 0;
  ++job->snap.version;
  running_by_hash_.erase(job->snap.content_hash);
  builds_done_.fetch_add(1);
  if (options_.on_build_end) options_.on_build_end(BuildOutcome::kDone);
  cv_.notify_all();
}

absl::Status JobManager::RunShards(Job& job, const std::vector<std::string>& shard_paths) {
  const int n = static_cast<int>(shard_paths.size());
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (job.cancel) return absl::CancelledError(stopping_ ? "service stopping" : "cancelled");
    // Cancel and ~JobManager write to it under mu_; only this thread changes it.
    job.wake.Reset(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK));
    if (!job.wake.valid())
      return absl::InternalError(absl::StrCat("eventfd: ", std::strerror(errno)));
  }
  // Whatever happens below, the wake descriptor is closed on return.
  struct CloseWake {
    std::mutex& mu;
    util::UniqueFd& fd;
    ~CloseWake() {
      std::lock_guard<std::mutex> lock(mu);
      fd.Reset();
    }
  } close_wake{mu_, job.wake};
  const int wake = job.wake.get();

  absl::Status error;  // the first failure (spawn or shard), or the cancellation
  std::vector<Shard> shards(static_cast<size_t>(n));
  int started = 0;
  for (; started < n; ++started) {
    Shard& s = shards[static_cast<size_t>(started)];
    s.err_path = absl::StrCat(JobDir(job.snap.id), "/shard-", started, ".err");
    auto args = job.worker_args;
    args.insert(args.end(), {"--shard", absl::StrCat(started, "/", n), "--out",
                             shard_paths[static_cast<size_t>(started)]});
    util::SpawnOptions o;
    o.out = util::Stream::kPipe;
    o.err = util::Stream::kFile;
    o.err_path = s.err_path;
    o.kill_with_parent_thread = true;  // a worker never outlives its service
    auto proc = options_.spawn(args, o);
    if (!proc.ok()) {
      error = absl::Status(proc.status().code(),
                           absl::StrFormat("shard %d/%d: %s", started, n, proc.status().message()));
      break;
    }
    s.proc = std::move(*proc);
  }
  shards.resize(static_cast<size_t>(started));  // the started ones are stopped and reaped below

  // Read "progress <done> <total>" lines and reap workers until every one is reaped; on the
  // first failure or a cancellation stop the others (SIGTERM, then SIGKILL after kill_grace).
  bool stopping_workers = false;
  int64_t kill_at_ns = 0;
  uint64_t reported_done = 0;  // cells in the job's snapshot
  auto running = [&] {
    return std::any_of(shards.begin(), shards.end(),
                       [](const Shard& s) { return !s.proc.reaped(); });
  };
  while (running()) {
    if (error.ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      if (job.cancel) error = absl::CancelledError(stopping_ ? "service stopping" : "cancelled");
    }
    const int64_t now_ns = options_.clock->MonotonicNs();
    if (!error.ok() && !stopping_workers) {
      for (auto& s : shards) s.proc.Kill(SIGTERM);
      stopping_workers = true;
      kill_at_ns = now_ns + std::chrono::nanoseconds(options_.kill_grace).count();
    } else if (stopping_workers && now_ns >= kill_at_ns) {
      for (auto& s : shards) s.proc.Kill(SIGKILL);
    }
    std::vector<pollfd> pfd;
    std::vector<Shard*> readers;
    if (!stopping_workers) pfd.push_back({wake, POLLIN, 0});
    bool exited_unreaped = stopping_workers;
    for (auto& s : shards) {
      if (s.proc.reaped()) continue;
      if (s.proc.stdout_fd() >= 0) {
        pfd.push_back({s.proc.stdout_fd(), POLLIN, 0});
        readers.push_back(&s);
      } else {
        exited_unreaped = true;  // stdout closed: it is ending, reap it soon
      }
    }
    // Without a closed-but-unreaped worker the pipes and the wake descriptor say when to look.
    ::poll(pfd.data(), pfd.size(), exited_unreaped ? 20 : -1);
    const size_t first_reader = stopping_workers ? 0 : 1;
    for (size_t i = 0; i < readers.size(); ++i) {
      if ((pfd[first_reader + i].revents & (POLLIN | POLLHUP | POLLERR)) != 0)
        ReadProgress(*readers[i]);
    }
    for (size_t i = 0; i < shards.size(); ++i) {
      Shard& s = shards[i];
      if (s.proc.reaped() || (s.proc.stdout_fd() >= 0 && !stopping_workers)) continue;
      if (!s.proc.TryWait()) continue;
      s.proc.CloseStdout();
      if (!s.proc.status().success() && error.ok()) {
        error =
            absl::InternalError(absl::StrFormat("shard %d/%d failed (%s): %s", i, n,
                                                s.proc.status().ToString(), Tail(s.err_path, 400)));
      }
    }
    uint64_t total_done = 0;
    for (const Shard& s : shards) total_done += s.done;
    if (total_done == reported_done) continue;
    reported_done = total_done;
    std::lock_guard<std::mutex> lock(mu_);
    const double secs = options_.clock->MsSince(job.start_ns) * 1e-3;
    job.snap.cells_done = std::min(total_done, job.snap.cells_total);
    job.snap.cells_per_second = secs > 0 ? static_cast<double>(total_done) / secs : 0;
    job.snap.eta_seconds = job.snap.cells_per_second > 0
                               ? static_cast<double>(job.snap.cells_total - job.snap.cells_done) /
                                     job.snap.cells_per_second
                               : -1;
    ++job.snap.version;
    cv_.notify_all();
  }
  return error;
}

void JobManager::Quarantine(const std::string& hash, const absl::Status& why) {
  std::error_code ec;
  const std::string dir = cache_dir_ + "/quarantine";
  fs::create_directories(dir, ec);
  const std::string to = absl::StrCat(dir, "/", hash, ".lut.", epoch_, "-", next_id_.load());
  fs::rename(LutPath(hash), to, ec);
  if (ec) fs::remove(LutPath(hash), ec);  // never serve it again, whatever happens
  std::error_code side_ec;
  fs::rename(LutPath(hash) + ".json", to + ".json", side_ec);
  quarantined_.fetch_add(1);
  std::fprintf(stderr, "lut-job: cached %s.lut failed verification (%s): moved to %s, rebuilding\n",
               hash.c_str(), std::string(why.message()).c_str(), to.c_str());
}

absl::StatusOr<LutSummary> JobManager::Summarise(const std::string& path, const std::string& hash,
                                                 bool verify_body) const {
  std::array<uint8_t, 32> expected{};
  if (hash.size() != 2 * expected.size() ||
      hash.find_first_not_of("0123456789abcdef") != std::string::npos) {
    return absl::DataLossError(absl::StrCat(path, ": the name is not a content hash"));
  }
  const std::string bytes = absl::HexStringToBytes(hash);
  std::memcpy(expected.data(), bytes.data(), expected.size());
  auto f = lut::LutFile::Open(path, expected, verify_body);
  if (!f.ok()) return f.status();
  LutSummary s;
  s.content_hash = f->content_hash_hex();
  s.path = fs::absolute(path).string();
  s.robot = f->header().robot;
  s.grid = f->grid();
  s.cspace_dims = f->cspace_dims();
  s.runs = f->header().total_runs;
  s.file_bytes = f->file_bytes();
  // Statistics only: a LUT without (or with a damaged) side file is still served.
  if (const absl::StatusOr<lut::SideFile> side = lut::ReadSideFile(path); side.ok()) {
    s.build_seconds = side->build_seconds;
  }
  if (!f->complete()) return absl::DataLossError(path + ": not a complete LUT");
  return s;
}

absl::StatusOr<JobSnapshot> JobManager::Get(const std::string& job_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return absl::NotFoundError(absl::StrCat("no job '", job_id, "'"));
  return it->second->snap;
}

absl::StatusOr<JobSnapshot> JobManager::WaitChange(const std::string& job_id, uint64_t after,
                                                   std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mu_);
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return absl::NotFoundError(absl::StrCat("no job '", job_id, "'"));
  const auto job = it->second;
  cv_.wait_for(lock, timeout, [&] { return job->snap.version > after || stopping_; });
  return job->snap;
}

std::vector<LutSummary> JobManager::List() const {
  std::vector<LutSummary> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(cache_dir_, ec)) {
    if (e.path().extension() != ".lut") continue;
    auto s = Summarise(e.path().string(), e.path().stem().string(), /*verify_body=*/false);
    if (s.ok()) out.push_back(*s);
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.content_hash < b.content_hash; });
  return out;
}

absl::StatusOr<LutSummary> JobManager::Lookup(const std::string& content_hash) const {
  if (content_hash.size() != 64 ||
      content_hash.find_first_not_of("0123456789abcdef") != std::string::npos) {
    return absl::InvalidArgumentError("content_hash must be 64 lowercase hex digits");
  }
  std::error_code ec;
  if (!fs::exists(LutPath(content_hash), ec))
    return absl::NotFoundError("no cached LUT " + content_hash);
  return Summarise(LutPath(content_hash), content_hash, /*verify_body=*/false);
}

int JobManager::running_jobs() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(running_by_hash_.size());
}

}  // namespace ilot::lutjob
