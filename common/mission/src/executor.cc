#include "ilot/mission/executor.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/util/status_macros.h"

namespace ilot::mission {
namespace {

int64_t Ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

std::string TargetName(const TaskRecord& t, bool pick) {
  const std::string& station = pick ? t.task.pick_station : t.task.place_station;
  return absl::StrCat(pick ? "the pick" : "the place",
                      station.empty() ? " (joint pose)" : " (station " + station + ")");
}

}  // namespace

const char* ToString(Phase p) {
  switch (p) {
    case Phase::kIdle:
      return "idle";
    case Phase::kToPick:
      return "to_pick";
    case Phase::kDwellPick:
      return "dwell_pick";
    case Phase::kToPlace:
      return "to_place";
    case Phase::kDwellPlace:
      return "dwell_place";
    case Phase::kHeld:
      return "held";
  }
  return "unknown";
}

Executor::Executor(MissionStore& store, Cell& cell, const util::Clock& clock, ExecutorConfig config)
    : store_(store), cell_(cell), clock_(clock), config_(std::move(config)) {
  clear_since_ns_ = clock_.MonotonicNs() - Ns(config_.resume_after_s);
}

void Executor::SetSafety(bool protective_stop, const std::string& reason) {
  std::lock_guard<std::mutex> lock(mu_);
  if (protective_stop) {
    stop_ = true;
    stop_reason_ = reason.empty() ? "protective stop" : reason;
  } else if (stop_) {
    stop_ = false;
    clear_since_ns_ = clock_.MonotonicNs();
  }
}

ExecutorSnapshot Executor::snapshot() const {
  std::lock_guard<std::mutex> lock(mu_);
  return snapshot_;
}

void Executor::Publish(const Mission* m) {
  std::lock_guard<std::mutex> lock(mu_);
  snapshot_ = {};
  if (m == nullptr || !active_) return;
  snapshot_.mission_id = m->id;
  snapshot_.state = m->state;
  snapshot_.task = m->current_task;
  snapshot_.phase = phase_;
}

std::vector<double> Executor::PlanningJoints(const std::vector<double>& q) const {
  std::vector<double> out;
  for (int j : config_.planning_joints) {
    if (j < 0 || static_cast<std::size_t>(j) >= q.size()) return {};  // not this robot's vector
    out.push_back(q[static_cast<std::size_t>(j)]);
  }
  return out;
}

absl::Status Executor::Step() {
  if (!recovered_) {
    ILOT_RETURN_IF_ERROR(Recover());
    recovered_ = true;
  }
  if (!active_) return StartNext();
  ILOT_ASSIGN_OR_RETURN(Mission m, store_.Get(*active_));
  bool stop = false;
  std::string reason;
  int64_t clear_since = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop = stop_;
    reason = stop_reason_;
    clear_since = clear_since_ns_;
  }
  const int64_t now = clock_.MonotonicNs();
  if (IsFinal(m.state) || m.state == State::kQueued ||
      (m.state == State::kHeld && m.held_by_operator)) {
    // Cancelled, aborted or held by a call: stop where the robot is and let it go.
    StopAndForget();
    Publish(nullptr);
    return absl::OkStatus();
  }
  if (m.state == State::kHeld) {  // automatically
    if (!stop && now - clear_since >= Ns(config_.resume_after_s)) {
      ILOT_ASSIGN_OR_RETURN(m, store_.AutoResume(m.id));
      phase_ = held_phase_;
      goal_sent_ = false;
      if (phase_ == Phase::kToPick || phase_ == Phase::kToPlace) {
        move_held_ns_ += now - held_since_ns_;
      } else {
        phase_start_ns_ = now;  // a dwell starts over
      }
    }
    Publish(&m);
    return absl::OkStatus();
  }
  // RUNNING
  if (stop) {
    ILOT_ASSIGN_OR_RETURN(m, store_.AutoHold(m.id, reason));
    held_phase_ = phase_;
    phase_ = Phase::kHeld;
    held_since_ns_ = now;
    Publish(&m);
    return absl::OkStatus();
  }
  if (restart_task_ || phase_ == Phase::kIdle) {
    ILOT_RETURN_IF_ERROR(BeginTask(m, restart_task_ ? "restart" : ""));
    ILOT_ASSIGN_OR_RETURN(m, store_.Get(m.id));
  }
  absl::Status st = StepRunning(m);
  if (active_) {
    auto now_m = store_.Get(*active_);
    Publish(now_m.ok() ? &*now_m : &m);
  } else {
    Publish(nullptr);
  }
  return st;
}

absl::Status Executor::Recover() {
  ILOT_ASSIGN_OR_RETURN(std::vector<Mission> active, store_.Active());
  for (std::size_t i = 0; i < active.size(); ++i) {
    const Mission& m = active[i];
    if (i > 0) {  // never happens with one executor per file; keep one robot, one mission
      ILOT_RETURN_IF_ERROR(store_
                               .Abort(m.id, absl::StrCat("at the restart, mission ", active[0].id,
                                                         " was active too"))
                               .status());
      continue;
    }
    active_ = m.id;
    restart_task_ = true;
    if (m.state == State::kRunning) {
      ILOT_RETURN_IF_ERROR(
          store_
              .Recovered(m.id, absl::StrCat("service restarted: task ", m.current_task,
                                            " runs again from its start"))
              .status());
      phase_ = Phase::kIdle;
    } else {
      ILOT_RETURN_IF_ERROR(
          store_
              .Recovered(m.id, absl::StrCat("service restarted while held: task ", m.current_task,
                                            " runs again from its start once the stop clears"))
              .status());
      phase_ = Phase::kHeld;
      held_phase_ = Phase::kIdle;
      held_since_ns_ = clock_.MonotonicNs();
    }
  }
  return absl::OkStatus();
}

absl::Status Executor::StartNext() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) return absl::OkStatus();  // nothing starts while the robot is stopped
  }
  for (int i = 0; i < 16; ++i) {  // a few expired missions per step at most
    ILOT_ASSIGN_OR_RETURN(std::optional<Mission> next, store_.NextQueued());
    if (!next) {
      Publish(nullptr);
      return absl::OkStatus();
    }
    if (next->deadline_unix_ns != 0 && clock_.UnixNs() >= next->deadline_unix_ns) {
      ILOT_RETURN_IF_ERROR(store_.Abort(next->id, "deadline passed before start").status());
      continue;
    }
    ILOT_ASSIGN_OR_RETURN(Mission m, store_.Start(next->id));
    active_ = m.id;
    absl::Status st = BeginTask(m, m.tasks[m.current_task].attempts > 0 ? "resumed" : "");
    Publish(&m);
    return st;
  }
  return absl::OkStatus();
}

absl::Status Executor::BeginTask(const Mission& m, const std::string& detail) {
  ILOT_ASSIGN_OR_RETURN(Mission started, store_.StartTask(m.id, m.current_task, detail));
  const int64_t now = clock_.MonotonicNs();
  phase_ = Phase::kToPick;
  goal_sent_ = false;
  restart_task_ = false;
  task_start_ns_ = phase_start_ns_ = now;
  move_held_ns_ = 0;
  if (!config_.part.empty()) {
    // The gripper is taken as empty on the way to the pick; a failure is retried at the grasp.
    (void)cell_.SetPart(config_.part, false);
  }
  return absl::OkStatus();
}

absl::Status Executor::StepRunning(const Mission& m) {
  switch (phase_) {
    case Phase::kToPick:
      return Move(m, true);
    case Phase::kToPlace:
      return Move(m, false);
    case Phase::kDwellPick:
      return Dwell(m, true);
    case Phase::kDwellPlace:
      return Dwell(m, false);
    case Phase::kIdle:
    case Phase::kHeld:
      break;
  }
  return absl::OkStatus();
}

absl::Status Executor::Move(const Mission& m, bool to_pick) {
  const TaskRecord& t = m.tasks[m.current_task];
  const std::vector<double>& q = to_pick ? t.task.pick_q : t.task.place_q;
  const std::vector<double> goal = PlanningJoints(q);
  const int64_t now = clock_.MonotonicNs();
  absl::Status cell_status;
  if (!goal_sent_) {
    cell_status = cell_.SetGoal(goal);
    if (absl::IsInvalidArgument(cell_status)) {
      return AbortActive(absl::StrCat("task ", m.current_task, ": planning refused ",
                                      TargetName(t, to_pick), ": ", cell_status.message()));
    }
    goal_sent_ = cell_status.ok();
  }
  if (goal_sent_) {
    absl::StatusOr<std::vector<double>> joints = cell_.Joints();
    if (joints.ok() && joints->size() == q.size()) {
      bool arrived = true;
      for (int j : config_.planning_joints) {
        const auto k = static_cast<std::size_t>(j);
        arrived = arrived && std::abs((*joints)[k] - q[k]) <= config_.tolerance;
      }
      if (arrived) {
        phase_ = to_pick ? Phase::kDwellPick : Phase::kDwellPlace;
        phase_start_ns_ = now;
        return absl::OkStatus();
      }
    } else if (!joints.ok()) {
      cell_status = joints.status();
    }
  }
  if (now - phase_start_ns_ - move_held_ns_ > Ns(config_.move_timeout_s)) {
    const std::string why =
        cell_status.ok() ? cell_.Diagnosis() : std::string(cell_status.message());
    return AbortActive(absl::StrFormat(
        "task %d: the robot did not reach %s within %g s%s", m.current_task, TargetName(t, to_pick),
        config_.move_timeout_s, why.empty() ? "" : absl::StrCat(" (", why, ")")));
  }
  return cell_status;
}

absl::Status Executor::Dwell(const Mission& m, bool at_pick) {
  const int64_t now = clock_.MonotonicNs();
  if (now - phase_start_ns_ < Ns(config_.dwell_s)) return absl::OkStatus();
  if (!config_.part.empty()) {
    const absl::Status st = cell_.SetPart(config_.part, at_pick);
    if (!st.ok()) {
      if (now - phase_start_ns_ > Ns(config_.dwell_s + config_.move_timeout_s)) {
        return AbortActive(absl::StrCat("task ", m.current_task, ": cspace SetPart(", config_.part,
                                        ", ", at_pick ? "on" : "off", ") failed: ", st.message()));
      }
      return st;  // retried next step
    }
  }
  if (at_pick) {
    ILOT_RETURN_IF_ERROR(store_.Grasped(m.id, m.current_task).status());
    phase_ = Phase::kToPlace;
    goal_sent_ = false;
    phase_start_ns_ = now;
    move_held_ns_ = 0;
    return absl::OkStatus();
  }
  const double cycle_s = static_cast<double>(now - task_start_ns_) * 1e-9;
  ILOT_ASSIGN_OR_RETURN(Mission done, store_.TaskDone(m.id, m.current_task, cycle_s));
  if (done.state == State::kCompleted) {
    active_.reset();
    phase_ = Phase::kIdle;
    return absl::OkStatus();
  }
  return BeginTask(done, "");
}

absl::Status Executor::AbortActive(const std::string& reason) {
  if (!active_) return absl::OkStatus();
  const absl::Status st = store_.Abort(*active_, reason).status();
  StopAndForget();
  return st;
}

void Executor::StopAndForget() {
  absl::StatusOr<std::vector<double>> joints = cell_.Joints();
  if (joints.ok()) {
    const std::vector<double> here = PlanningJoints(*joints);
    if (!here.empty()) (void)cell_.SetGoal(here);
  }
  active_.reset();
  phase_ = Phase::kIdle;
  restart_task_ = false;
}

}  // namespace ilot::mission
