#include "ilot/mission/mission.h"

#include "absl/strings/str_cat.h"

namespace ilot::mission {

const char* ToString(State s) {
  switch (s) {
    case State::kQueued:
      return "QUEUED";
    case State::kRunning:
      return "RUNNING";
    case State::kHeld:
      return "HELD";
    case State::kCompleted:
      return "COMPLETED";
    case State::kAborted:
      return "ABORTED";
    case State::kCancelled:
      return "CANCELLED";
  }
  return "UNKNOWN";
}

const char* ToString(EventType t) {
  switch (t) {
    case EventType::kSubmitted:
      return "SUBMITTED";
    case EventType::kStarted:
      return "STARTED";
    case EventType::kTaskStarted:
      return "TASK_STARTED";
    case EventType::kGrasped:
      return "GRASPED";
    case EventType::kTaskDone:
      return "TASK_DONE";
    case EventType::kHeld:
      return "HELD";
    case EventType::kResumed:
      return "RESUMED";
    case EventType::kCompleted:
      return "COMPLETED";
    case EventType::kAborted:
      return "ABORTED";
    case EventType::kCancelled:
      return "CANCELLED";
    case EventType::kRecovered:
      return "RECOVERED";
  }
  return "UNKNOWN";
}

const char* ToString(Action a) {
  switch (a) {
    case Action::kStart:
      return "start";
    case Action::kAutoHold:
      return "hold (automatic)";
    case Action::kAutoResume:
      return "resume (automatic)";
    case Action::kHold:
      return "hold";
    case Action::kResume:
      return "resume";
    case Action::kProgress:
      return "task progress";
    case Action::kAbort:
      return "abort";
    case Action::kCancel:
      return "cancel";
  }
  return "unknown";
}

absl::Status CheckTransition(const Mission& m, Action action) {
  const State s = m.state;
  bool ok = false;
  switch (action) {
    case Action::kStart:
      ok = s == State::kQueued;
      break;
    case Action::kAutoHold:
    case Action::kProgress:
      ok = s == State::kRunning;
      break;
    case Action::kAutoResume:
      ok = s == State::kHeld && !m.held_by_operator;
      break;
    case Action::kHold:
      ok =
          s == State::kQueued || s == State::kRunning || (s == State::kHeld && !m.held_by_operator);
      break;
    case Action::kResume:
      ok = s == State::kHeld && m.held_by_operator;
      break;
    case Action::kAbort:
    case Action::kCancel:
      ok = !IsFinal(s);
      break;
  }
  if (ok) return absl::OkStatus();
  std::string state = ToString(s);
  if (s == State::kHeld) state += m.held_by_operator ? " (by the operator)" : " (automatic)";
  return absl::FailedPreconditionError(
      absl::StrCat("mission ", m.id, " is ", state, ": cannot ", ToString(action)));
}

}  // namespace ilot::mission
