// Orchestrates LUT builds for the lut-job service: a content-addressed cache directory
// (<cache>/<hash>.lut + <hash>.lut.json), one job per content hash (identical requests share it),
// each job run as N shard worker processes — the same command a Kubernetes Indexed Job runs:
//   ilotctl lut build --robot R [--tool T]... --grid G --shard i/N --progress-lines --out S_i
// — then merged into the cache. Nothing under the final name exists until the merged file is
// complete and fsync'ed; leftovers of a crash are removed at start-up.
// Thread-safety: all public methods may be called from any thread.
#pragma once
#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/lut/lut_file.h"
#include "ilot/util/clock.h"

namespace ilot::lutjob {

enum class JobState { kRunning, kMerging, kDone, kFailed };

struct LutSummary {
  std::string content_hash;
  std::string path;
  std::string robot;
  grid::WorkspaceGrid grid;
  std::vector<int> cspace_dims;
  uint64_t runs = 0;
  uint64_t file_bytes = 0;
  double build_seconds = -1;
};

struct JobSnapshot {
  std::string id;
  std::string content_hash;
  JobState state = JobState::kRunning;
  uint64_t cells_done = 0, cells_total = 0;
  double cells_per_second = 0, eta_seconds = -1;
  std::string error;
  std::optional<LutSummary> lut;
  uint64_t version = 0;  ///< increases on every change (for watchers)
};

struct BuildRequest {
  std::string robot_yaml;
  std::vector<std::string> part_yaml;
  std::optional<grid::WorkspaceGrid> grid;
  lut::BodySelection bodies;
  int shards = 2;
};

struct SubmitResult {
  std::string job_id;
  std::string content_hash;
  bool cached = false;
  bool joined = false;
};

class JobManager {
 public:
  /// `worker` is the ilotctl executable that runs shard builds. `clock` times the builds (rate,
  /// ETA, build seconds); not owned, it must outlive this.
  JobManager(std::string cache_dir, std::string worker,
             const util::Clock& clock = util::RealClock::Instance());
  ~JobManager();  ///< stops running workers (SIGTERM) and joins

  /// InvalidArgument for a bad robot/part/grid (message names the problem).
  absl::StatusOr<SubmitResult> Submit(const BuildRequest& req);
  absl::StatusOr<JobSnapshot> Get(const std::string& job_id) const;
  /// Blocks until the job's version exceeds `after` or `timeout` passes.
  absl::StatusOr<JobSnapshot> WaitChange(const std::string& job_id, uint64_t after,
                                         std::chrono::milliseconds timeout) const;
  std::vector<LutSummary> List() const;
  absl::StatusOr<LutSummary> Lookup(const std::string& content_hash) const;

  int running_jobs() const;
  uint64_t cache_hits() const { return cache_hits_.load(); }
  uint64_t builds_done() const { return builds_done_.load(); }
  uint64_t builds_failed() const { return builds_failed_.load(); }

 private:
  struct Job;
  void Run(std::shared_ptr<Job> job, std::vector<std::string> worker_args, int shards);
  absl::StatusOr<LutSummary> Summarise(const std::string& path) const;
  std::string LutPath(const std::string& hash) const { return cache_dir_ + "/" + hash + ".lut"; }

  std::string cache_dir_;
  std::string worker_;
  const util::Clock& clock_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;    // by id
  std::map<std::string, std::string> running_by_hash_;  // hash -> id
  std::vector<std::thread> threads_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> next_id_{1};
  std::atomic<uint64_t> cache_hits_{0}, builds_done_{0}, builds_failed_{0};
};

}  // namespace ilot::lutjob
