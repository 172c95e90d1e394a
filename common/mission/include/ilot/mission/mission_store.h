// The mission store: every mission, task and event of one cell in one SQLite file (the C API,
// no ORM). Opened in WAL mode with synchronous=FULL, so a committed transaction survives a
// crash or power loss and an interrupted one (kill -9 mid-transaction) leaves no trace: every
// mutation below is one transaction that changes the mission and appends its event together,
// timestamped by the injected clock. Events carry the cell's sequence (INTEGER PRIMARY KEY
// AUTOINCREMENT: strictly increasing, never reused, even after the newest rows are gone).
//
//   auto store = MissionStore::Open("/var/lib/ilot/cell.db", clock);
//   auto r = (*store)->Submit(valid);                    // validate.h first
//   auto events = (*store)->EventsAfter(after_seq, 0, 500);
//
// Schema: `schema_version` holds one row; migrations run in order inside one transaction each
// at Open (kSchemaVersion is the newest). A file with a newer version than this build knows is
// refused (FailedPrecondition), never rewritten.
//   v1: missions, tasks, events.
//   v2: missions.held_by_operator (a v1 HELD mission becomes held by the operator: it waits
//       for an explicit Resume), tasks.attempts, an index of events by mission.
//
// One process owns a file (the service); the store is thread-safe (one connection under a
// mutex: SQLite calls are made under it, by design, and are short).
#pragma once
#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/mission/mission.h"
#include "ilot/util/clock.h"

namespace ilot::mission {

inline constexpr int kSchemaVersion = 2;

/// Brings the file at `path` (created if absent) to schema `target_version` (1..kSchemaVersion)
/// by the ordered migrations; tests use it to make an old file.
absl::Status MigrateDatabase(const std::string& path, int target_version);
/// The schema version of the file at `path` (0: no schema yet).
absl::StatusOr<int> SchemaVersionOf(const std::string& path);

struct SubmitResult {
  Mission mission;
  bool created = false;  ///< false: the idempotency key was known
};
struct ListPage {
  std::vector<Mission> missions;
  uint64_t next_after_id = 0;  ///< 0: no more
};

class MissionStore {
 public:
  /// Opens (creating and migrating as needed) the store at `path`. `clock` timestamps every
  /// transition (not owned; must outlive the store).
  static absl::StatusOr<std::unique_ptr<MissionStore>> Open(const std::string& path,
                                                            const util::Clock& clock);
  ~MissionStore();
  MissionStore(const MissionStore&) = delete;
  MissionStore& operator=(const MissionStore&) = delete;

  /// Stores a new QUEUED mission and its SUBMITTED event. With a known idempotency key: the
  /// mission it made (created = false), or AlreadyExists when the fingerprint differs.
  absl::StatusOr<SubmitResult> Submit(const ValidMission& m);
  /// NotFound for an unknown id.
  absl::StatusOr<Mission> Get(uint64_t id) const;
  /// Missions with id > after_id in id order, in `states` (all when empty), at most page_size.
  absl::StatusOr<ListPage> List(const std::vector<State>& states, uint64_t after_id,
                                std::size_t page_size) const;

  // Transitions (mission.h): each checks CheckTransition, updates the mission and appends its
  // event in one transaction; NotFound / FailedPrecondition change nothing.
  absl::StatusOr<Mission> Start(uint64_t id);
  /// A new attempt of task `task` (== current_task): attempts + 1, started now.
  absl::StatusOr<Mission> StartTask(uint64_t id, uint32_t task, const std::string& detail);
  absl::StatusOr<Mission> Grasped(uint64_t id, uint32_t task);
  /// Task `task` done (== current_task) with its cycle time; the last one completes the mission
  /// (TASK_DONE then COMPLETED, in the same transaction).
  absl::StatusOr<Mission> TaskDone(uint64_t id, uint32_t task, double cycle_time_s);
  absl::StatusOr<Mission> AutoHold(uint64_t id, const std::string& reason);
  absl::StatusOr<Mission> AutoResume(uint64_t id);
  absl::StatusOr<Mission> Hold(uint64_t id, const std::string& reason);
  absl::StatusOr<Mission> Resume(uint64_t id);
  absl::StatusOr<Mission> Abort(uint64_t id, const std::string& reason);
  absl::StatusOr<Mission> Cancel(uint64_t id, const std::string& reason);
  /// A RECOVERED event for a mission found RUNNING or HELD at start-up (detail says what
  /// happens next); the state is unchanged.
  absl::StatusOr<Mission> Recovered(uint64_t id, const std::string& detail);

  /// The queue's head: the QUEUED mission of highest priority, the oldest among equals.
  absl::StatusOr<std::optional<Mission>> NextQueued() const;
  /// Missions that own the robot: RUNNING, or HELD automatically (after a restart), by id.
  absl::StatusOr<std::vector<Mission>> Active() const;

  /// Events with sequence > after_sequence (of `mission_id` only, unless 0), in sequence
  /// order, at most `limit`.
  absl::StatusOr<std::vector<Event>> EventsAfter(uint64_t after_sequence, uint64_t mission_id,
                                                 std::size_t limit) const;
  /// The newest committed event's sequence (0 before the first).
  [[nodiscard]] uint64_t last_sequence() const { return last_sequence_.load(); }
  /// Blocks until last_sequence() > `sequence` or `timeout` passes (real time: a wake-up, not a
  /// decision). Returns whether it is.
  bool WaitForEventAfter(uint64_t sequence, std::chrono::milliseconds timeout) const;
  /// Wakes every WaitForEventAfter (shutdown).
  void WakeAll() const;

 private:
  MissionStore(sqlite3* db, const util::Clock& clock) : db_(db), clock_(clock) {}
  struct Transition;
  absl::StatusOr<Mission> Apply(uint64_t id, Action action, const Transition& t);
  absl::StatusOr<Mission> GetLocked(uint64_t id) const;
  absl::Status AppendEventLocked(const Event& e);

  sqlite3* db_;
  const util::Clock& clock_;
  mutable std::mutex mu_;  // guards db_ (one connection)
  std::atomic<uint64_t> last_sequence_{0};
  mutable std::mutex wait_mu_;
  mutable std::condition_variable wait_cv_;
};

}  // namespace ilot::mission
