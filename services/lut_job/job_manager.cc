#include "job_manager.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/lut/lut_request.h"
#include "ilot/util/atomic_file.h"
#include "ilot/util/text_file.h"

namespace ilot::lutjob {
namespace fs = std::filesystem;

struct JobManager::Job {
  JobSnapshot snap;
  std::vector<pid_t> pids;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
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

// Spawns argv with stdout to a pipe (returned) and stderr to `err_path`.
absl::StatusOr<std::pair<pid_t, int>> Spawn(const std::vector<std::string>& argv,
                                            const std::string& err_path) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return absl::InternalError("pipe failed");
  const pid_t pid = ::fork();
  if (pid < 0) return absl::InternalError("fork failed");
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a worker never outlives its service
    ::dup2(fds[1], STDOUT_FILENO);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) ::dup2(err, STDERR_FILENO);
    sigset_t none;
    sigemptyset(&none);
    pthread_sigmask(SIG_SETMASK, &none, nullptr);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    std::fprintf(stderr, "exec %s: %s\n", args[0], std::strerror(errno));
    ::_exit(127);
  }
  ::close(fds[1]);
  return std::pair{pid, fds[0]};
}

}  // namespace

JobManager::JobManager(std::string cache_dir, std::string worker)
    : cache_dir_(std::move(cache_dir)), worker_(std::move(worker)) {
  fs::create_directories(cache_dir_ + "/jobs");
  util::RemoveStaleTempFiles(cache_dir_);
  // Shards of builds that a crash interrupted are never resumed: remove them.
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(cache_dir_ + "/jobs", ec))
    fs::remove_all(e.path(), ec);
}

JobManager::~JobManager() {
  stopping_.store(true);
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [id, job] : jobs_) {
      for (pid_t p : job->pids) ::kill(p, SIGTERM);
    }
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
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
  if (g.Cells() <= 0 || !(g.cell_m > 0)) return absl::InvalidArgumentError("grid is empty");
  if (req.shards < 1 || req.shards > 64) return absl::InvalidArgumentError("shards must be 1..64");
  const std::string hash = lut::ContentHashHex(*robot, g, req.bodies);

  std::unique_lock<std::mutex> lock(mu_);
  if (auto it = running_by_hash_.find(hash); it != running_by_hash_.end()) {
    return SubmitResult{it->second, hash, false, true};
  }
  const std::string id = absl::StrCat("job-", next_id_.fetch_add(1));
  auto job = std::make_shared<Job>();
  job->snap.id = id;
  job->snap.content_hash = hash;
  if (fs::exists(LutPath(hash))) {
    lock.unlock();
    auto summary = Summarise(LutPath(hash));
    lock.lock();
    if (summary.ok()) {
      job->snap.state = JobState::kDone;
      job->snap.lut = *summary;
      job->snap.cells_done = job->snap.cells_total = static_cast<uint64_t>(summary->grid.Cells());
      job->snap.version = 1;
      jobs_[id] = job;
      cache_hits_.fetch_add(1);
      return SubmitResult{id, hash, true, false};
    }
    // A cached file that no longer validates is rebuilt (and replaced atomically).
  }
  const std::string dir = cache_dir_ + "/jobs/" + id;
  fs::create_directories(dir);
  std::vector<std::string> args = {worker_,
                                   "lut",
                                   "build",
                                   "--robot",
                                   dir + "/robot.yaml",
                                   "--grid",
                                   grid::FormatGrid(g),
                                   "--threads",
                                   "1",
                                   "--progress-lines"};
  if (auto st = WriteText(dir + "/robot.yaml", req.robot_yaml); !st.ok()) return st;
  for (size_t i = 0; i < req.part_yaml.size(); ++i) {
    const std::string p = absl::StrCat(dir, "/part", i, ".yaml");
    if (auto st = WriteText(p, req.part_yaml[i]); !st.ok()) return st;
    args.insert(args.end(), {"--tool", p});
  }
  args.insert(args.end(),
              {"--bodies", !req.bodies.parts ? "robot" : (!req.bodies.robot ? "parts" : "all")});
  job->snap.cells_total = static_cast<uint64_t>(g.Cells());
  jobs_[id] = job;
  running_by_hash_[hash] = id;
  threads_.emplace_back([this, job, args, shards = req.shards] { Run(job, args, shards); });
  return SubmitResult{id, hash, false, false};
}

void JobManager::Run(std::shared_ptr<Job> job, std::vector<std::string> worker_args, int shards) {
  const std::string dir = cache_dir_ + "/jobs/" + job->snap.id;
  auto fail = [&](const std::string& why) {
    std::lock_guard<std::mutex> lock(mu_);
    job->snap.state = JobState::kFailed;
    job->snap.error = why;
    ++job->snap.version;
    running_by_hash_.erase(job->snap.content_hash);
    builds_failed_.fetch_add(1);
    cv_.notify_all();
  };
  std::vector<int> fds;
  std::vector<std::string> shard_paths, err_paths;
  for (int i = 0; i < shards; ++i) {
    auto args = worker_args;
    shard_paths.push_back(absl::StrCat(dir, "/shard-", i, ".lut"));
    err_paths.push_back(absl::StrCat(dir, "/shard-", i, ".err"));
    args.insert(args.end(), {"--shard", absl::StrCat(i, "/", shards), "--out", shard_paths.back()});
    auto sp = Spawn(args, err_paths.back());
    if (!sp.ok()) return fail(std::string(sp.status().message()));
    std::lock_guard<std::mutex> lock(mu_);
    job->pids.push_back(sp->first);
    fds.push_back(sp->second);
  }
  // Read "progress <done> <total>" lines from every worker until all pipes close.
  std::vector<uint64_t> done(static_cast<size_t>(shards), 0);
  std::vector<std::string> partial(static_cast<size_t>(shards));
  int open = shards;
  while (open > 0) {
    std::vector<pollfd> pfd;
    for (int fd : fds) pfd.push_back({fd, POLLIN, 0});
    ::poll(pfd.data(), pfd.size(), 500);
    for (size_t i = 0; i < fds.size(); ++i) {
      if (fds[i] < 0 || (pfd[i].revents & (POLLIN | POLLHUP)) == 0) continue;
      char buf[4096];
      const ssize_t n = ::read(fds[i], buf, sizeof buf);
      if (n <= 0) {
        ::close(fds[i]);
        fds[i] = -1;
        --open;
        continue;
      }
      partial[i].append(buf, static_cast<size_t>(n));
      size_t nl;
      while ((nl = partial[i].find('\n')) != std::string::npos) {
        const std::string line = partial[i].substr(0, nl);
        partial[i].erase(0, nl + 1);
        unsigned long long d = 0, t = 0;
        if (std::sscanf(line.c_str(), "progress %llu %llu", &d, &t) == 2) done[i] = d;
      }
    }
    uint64_t total_done = 0;
    for (uint64_t d : done) total_done += d;
    std::lock_guard<std::mutex> lock(mu_);
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - job->start).count();
    job->snap.cells_done = std::min(total_done, job->snap.cells_total);
    job->snap.cells_per_second = s > 0 ? static_cast<double>(total_done) / s : 0;
    job->snap.eta_seconds =
        job->snap.cells_per_second > 0
            ? static_cast<double>(job->snap.cells_total - job->snap.cells_done) /
                  job->snap.cells_per_second
            : -1;
    ++job->snap.version;
    cv_.notify_all();
  }
  for (size_t i = 0; i < job->pids.size(); ++i) {
    int status = 0;
    ::waitpid(job->pids[i], &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      std::error_code ec;
      fs::remove_all(dir, ec);
      return fail(absl::StrFormat("shard %d/%d failed (%s): %s", i, shards,
                                  WIFSIGNALED(status) ? absl::StrCat("signal ", WTERMSIG(status))
                                                      : absl::StrCat("exit ", WEXITSTATUS(status)),
                                  Tail(err_paths[i], 400)));
    }
  }
  if (stopping_.load()) return fail("service stopping");
  {
    std::lock_guard<std::mutex> lock(mu_);
    job->snap.state = JobState::kMerging;
    ++job->snap.version;
    cv_.notify_all();
  }
  const std::string out = LutPath(job->snap.content_hash);
  if (auto st = lut::MergeLutShards(shard_paths, out); !st.ok())
    return fail(std::string(st.message()));
  lut::BuildStats stats;
  stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - job->start).count();
  stats.threads = shards;
  if (auto st = lut::WriteSideFile(out, stats); !st.ok()) return fail(std::string(st.message()));
  std::error_code ec;
  fs::remove_all(dir, ec);
  auto summary = Summarise(out);
  if (!summary.ok()) return fail(std::string(summary.status().message()));
  std::lock_guard<std::mutex> lock(mu_);
  job->snap.state = JobState::kDone;
  job->snap.lut = *summary;
  job->snap.cells_done = job->snap.cells_total;
  job->snap.eta_seconds = 0;
  ++job->snap.version;
  job->pids.clear();
  running_by_hash_.erase(job->snap.content_hash);
  builds_done_.fetch_add(1);
  cv_.notify_all();
}

absl::StatusOr<LutSummary> JobManager::Summarise(const std::string& path) const {
  auto f = lut::LutFile::Open(path, std::nullopt, /*verify_body=*/false);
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
  cv_.wait_for(lock, timeout, [&] { return job->snap.version > after || stopping_.load(); });
  return job->snap;
}

std::vector<LutSummary> JobManager::List() const {
  std::vector<LutSummary> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(cache_dir_, ec)) {
    if (e.path().extension() != ".lut") continue;
    auto s = Summarise(e.path().string());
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
  if (!fs::exists(LutPath(content_hash)))
    return absl::NotFoundError("no cached LUT " + content_hash);
  return Summarise(LutPath(content_hash));
}

int JobManager::running_jobs() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(running_by_hash_.size());
}

}  // namespace ilot::lutjob
