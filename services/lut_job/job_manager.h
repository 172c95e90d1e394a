// Orchestrates LUT builds for the lut-job service: a content-addressed cache directory
// (<cache>/<hash>.lut + <hash>.lut.json), one job per content hash (identical requests share it),
// each job run as N shard worker processes — the same command a Kubernetes Indexed Job runs:
//   ilotctl lut build --robot R [--tool T]... --grid G --shard i/N --progress-lines --out S_i
// — then merged into the cache. Nothing under the final name exists until the merged file is
// complete and fsync'ed; leftovers of a crash are removed at start-up.
// At most `max_running_jobs` jobs run at once, each on one of as many runner threads (created at
// start, joined at destruction); later jobs wait in a queue (state kRunning, no progress yet).
// A job's worker processes are owned by its runner thread alone (util::Subprocess): a failed
// shard, a spawn failure, Cancel or destruction stops the other shards (SIGTERM, SIGKILL after
// `kill_grace`) and reaps every one before the job is reported failed.
// Budgets: a request whose grid or build work exceeds `max_workspace_cells` or
// `max_build_work` (workspace cells x C-space cells) is refused before anything runs.
// Cache hits are verified: the file's header and body checksums and that its content hash is
// the one its name says; a file that fails is moved to <cache>/quarantine/ and rebuilt.
// Job ids are "job-<epoch>-<n>": the epoch is counted up in <cache>/epoch at every start (a new
// cache starts at the clock's unix seconds), so an id never names another job after a restart.
// Thread-safety: all public methods may be called from any thread.
#pragma once
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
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
#include "ilot/util/subprocess.h"

namespace ilot::lutjob {

enum class JobState { kRunning, kMerging, kDone, kFailed };

/// How a build that was queued ended (cache hits and joined requests are not builds):
/// done, failed (a shard worker, the merge, the job's files or the result's verification), or
/// cancelled (CancelJob, or the service stopping before it ended).
enum class BuildOutcome { kDone, kFailed, kCancelled };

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

/// Starts one shard worker (util::Subprocess::Spawn by default; a test seam for spawn failures).
using SpawnFn = std::function<absl::StatusOr<util::Subprocess>(const std::vector<std::string>& argv,
                                                               const util::SpawnOptions& options)>;

struct JobManagerOptions {
  std::string cache_dir;
  /// The shard worker command: {"/path/to/ilotctl"}; a shard's arguments ("lut build ...") are
  /// appended. argv[0] is a path (not searched in PATH).
  std::vector<std::string> worker;
  int max_running_jobs = 2;  ///< jobs built at once, 1..16 (each runs its shards as processes)
  /// How long stopped shards get between SIGTERM and SIGKILL.
  std::chrono::milliseconds kill_grace{3000};
  SpawnFn spawn;  ///< empty: util::Subprocess::Spawn
  /// Largest workspace grid a request may ask for (the index alone is 8 bytes a cell).
  uint64_t max_workspace_cells = 16'000'000;
  /// Largest build work, workspace cells x C-space cells (the thesis Baxter LUT: 8.7e10).
  double max_build_work = 2e12;
  /// Times the builds (rate, ETA, build seconds) and the kill grace; not owned, it must outlive
  /// the manager.
  const util::Clock* clock = &util::RealClock::Instance();
  /// Called once for every build when it ends (the service's ilot_lut_builds_total{result}),
  /// from the thread that ended it and with the manager's lock held: it must be quick and must
  /// not call the manager. Empty: nothing is reported.
  std::function<void(BuildOutcome)> on_build_end;
};

class JobManager {
 public:
  /// Creates the cache directory (and <cache>/jobs), removes leftovers of a crash and starts the
  /// runner threads. InvalidArgument for bad options, Internal when the directory cannot be made.
  static absl::StatusOr<std::unique_ptr<JobManager>> Create(JobManagerOptions options);
  ~JobManager();  ///< stops running workers (SIGTERM, then SIGKILL), reaps them and joins
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  /// InvalidArgument for a bad robot/part/grid or one over the budgets (message names the
  /// field); Internal when the job's files cannot be written (the job is then failed with that
  /// reason).
  absl::StatusOr<SubmitResult> Submit(const BuildRequest& req);
  /// Stops a queued or running job: it fails with "cancelled" once every worker is reaped.
  /// NotFound for an unknown id, FailedPrecondition for a job that already ended.
  absl::Status Cancel(const std::string& job_id);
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
  /// Cached files that failed verification on a hit and were moved to <cache>/quarantine.
  uint64_t quarantined() const { return quarantined_.load(); }
  /// This start's epoch (the middle of every job id).
  uint64_t epoch() const { return epoch_; }

 private:
  struct Job;
  JobManager(JobManagerOptions options, uint64_t epoch);
  void RunnerLoop();
  void Run(const std::shared_ptr<Job>& job);
  /// Runs the job's shard workers until every one is reaped; OK when all succeeded.
  absl::Status RunShards(Job& job, const std::vector<std::string>& shard_paths);
  /// Ends the job as failed with `why`; `outcome` is what on_build_end reports. Requires mu_.
  void Fail(Job& job, const std::string& why, BuildOutcome outcome = BuildOutcome::kFailed);
  /// The LUT at `path`; its header's content hash must be `hash`; `verify_body` checks the
  /// body checksum too (every cache hit).
  absl::StatusOr<LutSummary> Summarise(const std::string& path, const std::string& hash,
                                       bool verify_body) const;
  /// Moves a cached LUT (and its side file) that failed verification to <cache>/quarantine.
  void Quarantine(const std::string& hash, const absl::Status& why);
  std::string LutPath(const std::string& hash) const { return cache_dir_ + "/" + hash + ".lut"; }
  std::string JobDir(const std::string& id) const { return cache_dir_ + "/jobs/" + id; }

  const JobManagerOptions options_;
  const std::string cache_dir_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;    // by id
  std::map<std::string, std::string> running_by_hash_;  // hash -> id (queued or running)
  std::deque<std::shared_ptr<Job>> queue_;              // submitted, not yet run
  std::vector<std::thread> runners_;                    // options_.max_running_jobs threads
  bool stopping_ = false;                               // guarded by mu_
  const uint64_t epoch_;
  std::atomic<uint64_t> next_id_{1};
  std::atomic<uint64_t> cache_hits_{0}, builds_done_{0}, builds_failed_{0}, quarantined_{0};
};

}  // namespace ilot::lutjob
