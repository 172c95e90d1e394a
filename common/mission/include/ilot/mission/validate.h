// Validation of a mission request where it enters (the service calls it before the store):
// every problem is an InvalidArgument whose message starts with the field, e.g.
// "tasks[2].pick.station: no station named 'oven' (stations: pick, place)".
//   auto valid = Validate(request, scenario.stations, scenario.robot, clock.UnixNs());
//   if (!valid.ok()) return valid.status();   // nothing stored
#pragma once
#include <cstdint>
#include <span>

#include "absl/status/statusor.h"
#include "ilot/mission/mission.h"
#include "ilot/robot/robot_model.h"
#include "ilot/scenario/scenario.h"

namespace ilot::mission {

/// Checks `req` and resolves its targets to full joint vectors of `robot`:
///  - tasks: 1 to kMaxTasks;
///  - a target is a station of `stations`, a joint pose or a position (exactly one of them); a
///    pose has one finite value per joint of `robot`, each within its limits; a position has 3
///    finite values and must be reachable: robot::SolvePositionIk on `planning_robot` (its tool
///    point: the wrist centre or the flange), "unreachable" otherwise; without a planning robot
///    positions are refused;
///  - priority in [kMinPriority, kMaxPriority];
///  - deadline_unix_ns: 0 or later than `now_unix_ns`;
///  - idempotency_key <= kMaxIdempotencyKey printable ASCII characters, description <=
///    kMaxDescription bytes.
absl::StatusOr<ValidMission> Validate(const MissionRequest& req,
                                      std::span<const scenario::Station> stations,
                                      const robot::RobotModel& robot, int64_t now_unix_ns,
                                      const robot::RobotModel* planning_robot = nullptr);

/// A free-text reason (Cancel, Hold): InvalidArgument naming `field` beyond kMaxReason bytes or
/// with control characters.
absl::Status ValidateReason(const std::string& reason, const char* field);

}  // namespace ilot::mission
