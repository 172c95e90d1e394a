#include "ilot/mission/validate.h"

#include <cmath>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "ilot/robot/inverse_kinematics.h"

namespace ilot::mission {
namespace {

absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

// Resolves one target to (station name, full joint vector).
absl::Status Resolve(const Target& t, const std::string& field,
                     std::span<const scenario::Station> stations, const robot::RobotModel& robot,
                     const robot::RobotModel* planning_robot, std::string* station,
                     std::vector<double>* q) {
  const std::vector<robot::Joint>& joints = robot.joints();
  if (static_cast<int>(!t.station.empty()) + static_cast<int>(!t.joints.empty()) +
          static_cast<int>(!t.position_m.empty()) >
      1) {
    return Invalid(field, "give one of station, joints, position_m");
  }
  if (!t.position_m.empty()) {
    const std::string f = field + ".position_m";
    if (t.position_m.size() != 3) return Invalid(f, "expected x, y, z");
    for (const double v : t.position_m) {
      if (!std::isfinite(v)) return Invalid(f, "not a finite number");
    }
    if (planning_robot == nullptr) return Invalid(f, "positions need the planning robot");
    const Eigen::Vector3d p(t.position_m[0], t.position_m[1], t.position_m[2]);
    absl::StatusOr<std::vector<double>> qp = robot::SolvePositionIk(*planning_robot, p);
    if (!qp.ok()) return Invalid(f, absl::StrCat("unreachable: ", qp.status().message()));
    station->clear();
    *q = planning_robot->FullConfig(*qp);
    return absl::OkStatus();
  }
  if (!t.station.empty()) {
    for (const scenario::Station& s : stations) {
      if (s.name == t.station) {
        *station = s.name;
        *q = s.q;
        return absl::OkStatus();
      }
    }
    std::vector<std::string> names;
    for (const scenario::Station& s : stations) names.push_back(s.name);
    return Invalid(field + ".station",
                   absl::StrCat("no station named '", t.station.substr(0, 64), "' (stations: ",
                                names.empty() ? "none" : absl::StrJoin(names, ", "), ")"));
  }
  if (t.joints.empty()) return Invalid(field, "missing: give a station, joints or position_m");
  if (t.joints.size() != joints.size()) {
    return Invalid(field + ".joints",
                   absl::StrCat(t.joints.size(), " values, the robot ", robot.name(), " has ",
                                joints.size(), " joints"));
  }
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const double v = t.joints[i];
    const std::string f = absl::StrCat(field, ".joints[", i, "] (", joints[i].name, ")");
    if (!std::isfinite(v)) return Invalid(f, "not a finite number");
    if (v < joints[i].min || v > joints[i].max) {
      const bool rev = joints[i].type == robot::JointType::kRevolute;
      const double k = rev ? 180.0 / std::numbers::pi : 1.0;
      return Invalid(f, absl::StrFormat("%g %s outside the joint limits [%g, %g]", v * k,
                                        rev ? "deg" : "m", joints[i].min * k, joints[i].max * k));
    }
  }
  station->clear();
  *q = t.joints;
  return absl::OkStatus();
}

bool Printable(const std::string& s) {
  for (const char c : s) {
    if (c < 0x20 || c > 0x7e) return false;
  }
  return true;
}

void AppendJoints(std::string* out, const std::vector<double>& q) {
  for (const double v : q) absl::StrAppendFormat(out, "%.17g,", v);
}

}  // namespace

absl::Status ValidateReason(const std::string& reason, const char* field) {
  if (reason.size() > kMaxReason) {
    return Invalid(field, absl::StrCat(reason.size(), " bytes, at most ", kMaxReason));
  }
  for (const char c : reason) {
    if (static_cast<unsigned char>(c) < 0x20) return Invalid(field, "control characters");
  }
  return absl::OkStatus();
}

absl::StatusOr<ValidMission> Validate(const MissionRequest& req,
                                      std::span<const scenario::Station> stations,
                                      const robot::RobotModel& robot, int64_t now_unix_ns,
                                      const robot::RobotModel* planning_robot) {
  if (req.tasks.empty()) return Invalid("tasks", "empty mission: give at least one task");
  if (req.tasks.size() > kMaxTasks) {
    return Invalid("tasks", absl::StrCat(req.tasks.size(), " tasks, at most ", kMaxTasks,
                                         " per mission (split the order)"));
  }
  if (req.priority < kMinPriority || req.priority > kMaxPriority) {
    return Invalid("priority",
                   absl::StrCat(req.priority, " outside [", kMinPriority, ", ", kMaxPriority, "]"));
  }
  if (req.deadline_unix_ns < 0) return Invalid("deadline_unix_ns", "negative");
  if (req.deadline_unix_ns != 0 && req.deadline_unix_ns <= now_unix_ns) {
    return Invalid("deadline_unix_ns",
                   absl::StrFormat("in the past (%.3f s before now)",
                                   static_cast<double>(now_unix_ns - req.deadline_unix_ns) * 1e-9));
  }
  if (req.idempotency_key.size() > kMaxIdempotencyKey) {
    return Invalid("idempotency_key", absl::StrCat(req.idempotency_key.size(),
                                                   " characters, at most ", kMaxIdempotencyKey));
  }
  if (!Printable(req.idempotency_key)) {
    return Invalid("idempotency_key", "only printable ASCII characters");
  }
  if (req.description.size() > kMaxDescription) {
    return Invalid("description",
                   absl::StrCat(req.description.size(), " bytes, at most ", kMaxDescription));
  }
  for (const char c : req.description) {
    if (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != '\t') {
      return Invalid("description", "control characters");
    }
  }
  ValidMission v;
  v.priority = req.priority;
  v.deadline_unix_ns = req.deadline_unix_ns;
  v.idempotency_key = req.idempotency_key;
  v.description = req.description;
  v.submitted_by = req.submitted_by;
  absl::StrAppend(&v.fingerprint, "p=", req.priority, ";d=", req.deadline_unix_ns,
                  ";desc=", req.description.size(), ":", req.description, ";");
  for (std::size_t i = 0; i < req.tasks.size(); ++i) {
    const std::string f = absl::StrCat("tasks[", i, "]");
    ResolvedTask t;
    if (absl::Status st = Resolve(req.tasks[i].pick, f + ".pick", stations, robot, planning_robot,
                                  &t.pick_station, &t.pick_q);
        !st.ok()) {
      return st;
    }
    if (absl::Status st = Resolve(req.tasks[i].place, f + ".place", stations, robot, planning_robot,
                                  &t.place_station, &t.place_q);
        !st.ok()) {
      return st;
    }
    // The fingerprint names what was asked (a station, or the joints), so a renamed station's
    // same joints are still a different request.
    absl::StrAppend(&v.fingerprint, "t", i, ":", t.pick_station, "@");
    AppendJoints(&v.fingerprint, req.tasks[i].pick.position_m);
    if (t.pick_station.empty()) AppendJoints(&v.fingerprint, t.pick_q);
    absl::StrAppend(&v.fingerprint, ">", t.place_station, "@");
    AppendJoints(&v.fingerprint, req.tasks[i].place.position_m);
    if (t.place_station.empty()) AppendJoints(&v.fingerprint, t.place_q);
    absl::StrAppend(&v.fingerprint, ";");
    v.tasks.push_back(std::move(t));
  }
  return v;
}

}  // namespace ilot::mission
