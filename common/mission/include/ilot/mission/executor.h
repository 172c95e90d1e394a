// The mission executor: runs the queue's missions on the robot, one task at a time, through a
// small Cell interface (the service implements it with planning, the controller and cspace; the
// tests with a fake). Step() is called periodically (the service: every 20 ms) and does one
// step of this state machine; every decision it takes goes through the store (mission_store.h),
// so that a restart finds it where it was.
//
//   task i: TASK_STARTED -> to_pick (goal sent to planning, wait until arrived within the
//           tolerance) -> dwell_pick (dwell_s, then SetPart(part, on): GRASPED) -> to_place ->
//           dwell_place (dwell_s, then SetPart(part, off): TASK_DONE with its cycle time) -> i+1
//
// Rules (the design decisions, documented in mission.proto too):
//  - Queue: the QUEUED mission of highest priority, the oldest among equals; one at a time. A
//    mission still QUEUED at its deadline is aborted when it would start ("deadline passed
//    before start"); a running mission is not stopped by its deadline.
//  - Protective stop (the safety monitor: a person in the way, a stale input): the running
//    mission is HELD automatically at once; once the stop has been clear for resume_after_s it
//    resumes by itself where it was (the goal is sent again, a dwell starts over).
//  - Operator Hold / Cancel: the robot is stopped where it is (the goal becomes its current
//    joints) and released; after Resume the mission queues again and its current task is run
//    again from its start.
//  - Restart (first Step after construction): a mission found RUNNING gets a RECOVERED event
//    and its current task is run again from its start (from the pick: whether the part was
//    held is not known); completed tasks never run again. One found HELD automatically stays
//    held until the stop clears, then does the same.
//  - At every task start the part is switched off (the gripper is taken as empty on the way to
//    the pick), then on at the grasp and off at the release.
//  - Arrival: every planning joint within tolerance of the goal (joint space, rad or m); joints
//    the planner does not move are not compared. A move that does not arrive within
//    move_timeout_s (time held not counted) aborts the mission naming the task and target;
//    planning refusing the goal (InvalidArgument) aborts it at once with planning's message.
//  - Cycle time: from the task's start to its release on the monotonic clock, held time
//    included.
// Threading: Step() from one thread; SetSafety() and snapshot() from any.
#pragma once
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/mission/mission_store.h"
#include "ilot/util/clock.h"

namespace ilot::mission {

/// What the executor needs of the cell. Calls may block briefly (each has its own deadline).
class Cell {
 public:
  virtual ~Cell() = default;
  /// Sends planning its goal (planning joints). InvalidArgument: planning refuses this goal;
  /// other errors are retried.
  virtual absl::Status SetGoal(std::span<const double> q_planning) = 0;
  /// The robot's current full joint vector.
  virtual absl::StatusOr<std::vector<double>> Joints() = 0;
  /// Switches the grasped-part LUT part on or off.
  virtual absl::Status SetPart(const std::string& part, bool enabled) = 0;
  /// Why the robot may not be moving (planning's last outcome, the controller's stops), for the
  /// reason of a move that timed out; "" when nothing is known.
  virtual std::string Diagnosis() { return ""; }
};

struct ExecutorConfig {
  /// Index into the full joint vector of each planning joint (RobotModel::axes()[k].joint).
  std::vector<int> planning_joints;
  double tolerance = 0.02;  ///< rad / m, every planning joint
  double dwell_s = 0.5;
  double move_timeout_s = 60.0;
  double resume_after_s = 0.5;  ///< the stop clear this long before an automatic resume
  std::string part;             ///< cspace part switched at grasp/release; empty: none
};

enum class Phase { kIdle, kToPick, kDwellPick, kToPlace, kDwellPlace, kHeld };
const char* ToString(Phase p);

struct ExecutorSnapshot {
  uint64_t mission_id = 0;  ///< 0: none active
  State state = State::kQueued;
  uint32_t task = 0;
  Phase phase = Phase::kIdle;
};

class Executor {
 public:
  /// `store`, `cell`, `clock` are not owned and must outlive the executor.
  Executor(MissionStore& store, Cell& cell, const util::Clock& clock, ExecutorConfig config);

  /// One step. Errors are the store's (the step is retried by the next call) or the cell's
  /// when it matters for the log; a mission's failure is not an error (it is aborted).
  absl::Status Step();
  /// The safety monitor's latest verdict (any thread).
  void SetSafety(bool protective_stop, const std::string& reason);
  [[nodiscard]] ExecutorSnapshot snapshot() const;

 private:
  absl::Status Recover();
  absl::Status StartNext();
  absl::Status BeginTask(const Mission& m, const std::string& detail);
  absl::Status StepRunning(const Mission& m);
  absl::Status Move(const Mission& m, bool to_pick);
  absl::Status Dwell(const Mission& m, bool at_pick);
  absl::Status AbortActive(const std::string& reason);
  /// Stops the robot where it is (the goal = its joints) and forgets the active mission.
  void StopAndForget();
  [[nodiscard]] std::vector<double> PlanningJoints(const std::vector<double>& q) const;
  void Publish(const Mission* m);

  MissionStore& store_;
  Cell& cell_;
  const util::Clock& clock_;
  const ExecutorConfig config_;
  bool recovered_ = false;
  std::optional<uint64_t> active_;
  Phase phase_ = Phase::kIdle;       // of the active mission; kHeld while automatically held
  Phase held_phase_ = Phase::kIdle;  // the phase to go back to after an automatic hold
  bool goal_sent_ = false;
  bool restart_task_ = false;  // the task must be started again (recovery)
  int64_t task_start_ns_ = 0, phase_start_ns_ = 0, held_since_ns_ = 0;
  int64_t move_held_ns_ = 0;  // held time within the current move (not counted as moving)

  mutable std::mutex mu_;  // guards the fields below
  bool stop_ = false;
  std::string stop_reason_;
  int64_t clear_since_ns_ = 0;
  ExecutorSnapshot snapshot_;
};

}  // namespace ilot::mission
