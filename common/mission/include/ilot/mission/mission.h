// Missions of one cell: what an MES orders (an ordered list of pick-and-place tasks between named
// stations of the scenario or explicit joint poses), their lifecycle and their events. Plain C++
// values; mission_store.h persists them, validate.h checks a request, executor.h runs them.
//
// Lifecycle (ISA-95 job orders / PackML), the actions and the states they are allowed from:
//   Start        QUEUED -> RUNNING                     (the executor takes the queue's head)
//   AutoHold     RUNNING -> HELD (held_by_operator = false: a protective stop, a person)
//   AutoResume   HELD (automatic) -> RUNNING           (the stop cleared)
//   Hold         QUEUED | RUNNING | HELD (automatic) -> HELD (held_by_operator = true)
//   Resume       HELD (operator) -> QUEUED             (back in the queue, current task kept)
//   Progress     RUNNING: a task started / grasped / done; the last one done -> COMPLETED
//   Abort        QUEUED | RUNNING | HELD -> ABORTED (reason)
//   Cancel       QUEUED | RUNNING | HELD -> CANCELLED (reason)
// COMPLETED, ABORTED and CANCELLED are final. CheckTransition says whether an action is allowed
// (FailedPrecondition naming the state otherwise).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace ilot::mission {

/// Values equal to the proto's MissionState (mission.proto), so conversions are casts.
enum class State : int { kQueued = 1, kRunning, kHeld, kCompleted, kAborted, kCancelled };
const char* ToString(State s);
[[nodiscard]] inline bool IsFinal(State s) {
  return s == State::kCompleted || s == State::kAborted || s == State::kCancelled;
}

/// Values equal to the proto's MissionEventType.
enum class EventType : int {
  kSubmitted = 1,
  kStarted,
  kTaskStarted,
  kGrasped,
  kTaskDone,
  kHeld,
  kResumed,
  kCompleted,
  kAborted,
  kCancelled,
  kRecovered,
};
const char* ToString(EventType t);

enum class Action { kStart, kAutoHold, kAutoResume, kHold, kResume, kProgress, kAbort, kCancel };
const char* ToString(Action a);

/// Largest number of tasks in one mission (a shift of pick-and-place cycles is far fewer; a
/// bigger order is split by the MES).
inline constexpr std::size_t kMaxTasks = 100;
inline constexpr int kMinPriority = 0, kMaxPriority = 100;
inline constexpr std::size_t kMaxIdempotencyKey = 128;
inline constexpr std::size_t kMaxDescription = 256;
inline constexpr std::size_t kMaxReason = 256;

/// Where the robot goes, as requested: exactly one of a station name, a full joint vector (rad /
/// m) or a tool-point position (m, robot base frame 0; resolved by inverse kinematics).
struct Target {
  std::string station;             ///< non-empty: a scenario station
  std::vector<double> joints;      ///< one value per joint of the robot model
  std::vector<double> position_m;  ///< x, y, z of the tool point in the base frame
};
struct TaskRequest {
  Target pick, place;
};
struct MissionRequest {
  std::vector<TaskRequest> tasks;
  int priority = 0;
  int64_t deadline_unix_ns = 0;  ///< 0: none
  std::string idempotency_key;   ///< empty: none
  std::string description;
  std::string submitted_by;  ///< the caller (set by the service, not the request)
};

/// A task with its targets resolved to full joint vectors.
struct ResolvedTask {
  std::string pick_station, place_station;  ///< "" for an explicit joint pose
  std::vector<double> pick_q, place_q;
};
/// A request that passed validation (validate.h): what the store accepts.
struct ValidMission {
  std::vector<ResolvedTask> tasks;
  int priority = 0;
  int64_t deadline_unix_ns = 0;
  std::string idempotency_key;
  std::string description;
  std::string submitted_by;
  /// Canonical text of the request (tasks, priority, deadline, description): the same
  /// idempotency key with another fingerprint is a different request.
  std::string fingerprint;
};

struct TaskRecord {
  ResolvedTask task;
  bool done = false;
  uint32_t attempts = 0;
  int64_t started_unix_ns = 0, finished_unix_ns = 0;
  double cycle_time_s = 0;
};

struct Mission {
  uint64_t id = 0;
  State state = State::kQueued;
  std::string reason;
  bool held_by_operator = false;
  int priority = 0;
  int64_t deadline_unix_ns = 0;
  std::string idempotency_key, description, submitted_by;
  uint32_t current_task = 0;
  std::vector<TaskRecord> tasks;
  int64_t created_unix_ns = 0, updated_unix_ns = 0;
};

struct Event {
  uint64_t sequence = 0;  ///< the cell's event sequence, from 1
  uint64_t mission_id = 0;
  EventType type = EventType::kSubmitted;
  State state = State::kQueued;  ///< after the event
  uint32_t task = 0;
  std::string detail;
  double cycle_time_s = 0;
  int64_t time_unix_ns = 0;
};

/// OK when `action` is allowed for `m` now, else FailedPrecondition naming its state.
absl::Status CheckTransition(const Mission& m, Action action);

}  // namespace ilot::mission
