#include "mission_convert.h"

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace ilot::missionsvc {
namespace {

mission::Target FromProto(const v1::Target& t) {
  mission::Target out;
  if (t.has_joints()) {
    out.joints.assign(t.joints().values().begin(), t.joints().values().end());
  } else if (t.has_position_m()) {
    out.position_m = {t.position_m().x(), t.position_m().y(), t.position_m().z()};
  } else {
    out.station = t.station();
  }
  return out;
}

void TargetToProto(const std::string& station, const std::vector<double>& q, v1::Target* out) {
  if (!station.empty()) {
    out->set_station(station);
  } else {
    out->mutable_joints()->mutable_values()->Assign(q.begin(), q.end());
  }
}

constexpr char kTokenPrefix[] = "after:";

}  // namespace

mission::MissionRequest FromProto(const v1::SubmitMissionRequest& req) {
  mission::MissionRequest r;
  for (const v1::PickPlaceTask& t : req.tasks()) {
    r.tasks.push_back({FromProto(t.pick()), FromProto(t.place())});
  }
  r.priority = req.priority();
  r.deadline_unix_ns = req.deadline_unix_ns();
  r.idempotency_key = req.idempotency_key();
  r.description = req.description();
  return r;
}

void ToProto(const mission::Mission& m, v1::Mission* out) {
  out->set_id(m.id);
  out->set_state(static_cast<v1::MissionState>(m.state));
  out->set_reason(m.reason);
  out->set_held_by_operator(m.held_by_operator);
  out->set_priority(m.priority);
  out->set_deadline_unix_ns(m.deadline_unix_ns);
  out->set_idempotency_key(m.idempotency_key);
  out->set_description(m.description);
  out->set_current_task(m.current_task);
  out->set_created_unix_ns(m.created_unix_ns);
  out->set_updated_unix_ns(m.updated_unix_ns);
  out->set_submitted_by(m.submitted_by);
  for (const mission::TaskRecord& r : m.tasks) {
    v1::TaskStatus* t = out->add_tasks();
    TargetToProto(r.task.pick_station, r.task.pick_q, t->mutable_task()->mutable_pick());
    TargetToProto(r.task.place_station, r.task.place_q, t->mutable_task()->mutable_place());
    t->set_pick_station(r.task.pick_station);
    t->set_place_station(r.task.place_station);
    t->mutable_pick_joints()->Assign(r.task.pick_q.begin(), r.task.pick_q.end());
    t->mutable_place_joints()->Assign(r.task.place_q.begin(), r.task.place_q.end());
    t->set_done(r.done);
    t->set_attempts(r.attempts);
    t->set_started_unix_ns(r.started_unix_ns);
    t->set_finished_unix_ns(r.finished_unix_ns);
    t->set_cycle_time_s(r.cycle_time_s);
  }
}

void ToProto(const mission::Event& e, v1::MissionEvent* out) {
  out->mutable_header()->set_sequence(e.sequence);
  out->mutable_header()->set_source_time_unix_ns(e.time_unix_ns);
  out->set_mission_id(e.mission_id);
  out->set_type(static_cast<v1::MissionEventType>(e.type));
  out->set_state(static_cast<v1::MissionState>(e.state));
  out->set_task(e.task);
  out->set_detail(e.detail);
  out->set_cycle_time_s(e.cycle_time_s);
}

absl::StatusOr<std::vector<mission::State>> StatesFromProto(const v1::ListMissionsRequest& req) {
  std::vector<mission::State> out;
  for (int i = 0; i < req.states_size(); ++i) {
    const int v = req.states(i);
    if (v < static_cast<int>(mission::State::kQueued) ||
        v > static_cast<int>(mission::State::kCancelled)) {
      return absl::InvalidArgumentError(absl::StrCat("states[", i, "]: ", v, " is not a state"));
    }
    out.push_back(static_cast<mission::State>(v));
  }
  return out;
}

absl::StatusOr<uint64_t> ParsePageToken(const std::string& token) {
  if (token.empty()) return 0;
  uint64_t id = 0;
  if (token.rfind(kTokenPrefix, 0) != 0 ||
      !absl::SimpleAtoi(token.substr(sizeof(kTokenPrefix) - 1), &id) || id == 0) {
    return absl::InvalidArgumentError(
        "page_token: not a token from a previous ListMissionsResponse");
  }
  return id;
}

std::string PageToken(uint64_t after_id) {
  return after_id == 0 ? std::string() : absl::StrCat(kTokenPrefix, after_id);
}

}  // namespace ilot::missionsvc
