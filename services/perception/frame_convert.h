// Conversions between the perception protos and the scenario / perception library types, with
// the validation a frame from the wire needs before it may touch the grid: the sensor must
// exist in the scenario, the data kind must be the sensor's kind, sizes and scan geometry must
// match the sensor's spec, and values must be finite (z-depths and ranges >= 0; 0 = no return).
//   Checked<sensors::SensorFrame> f = FrameFromProto(msg, sc);
//   if (const Rejection* r = std::get_if<Rejection>(&f)) Count(r->reason);
// No algorithm here: the grid and the rig do the work.
#pragma once
#include <cstdint>
#include <string>
#include <variant>

#include "absl/status/statusor.h"
#include "ilot/perception/semantic_grid.h"
#include "ilot/perception/types.h"
#include "ilot/scenario/scenario.h"
#include "ilot/sensors/sensor_frame.h"
#include "ilot/v1/perception.pb.h"

namespace ilot::perceptionsvc {

/// Why an input was refused: `reason` is the metric label (unknown_sensor, wrong_kind,
/// wrong_size, non_finite, out_of_range, no_timestamp, empty; the service adds clock_skew,
/// out_of_order, late, fuse_failed), `message` the logged detail.
struct Rejection {
  std::string reason;
  std::string message;
};

template <class T>
using Checked = std::variant<T, Rejection>;

/// Index of the scenario sensor called `name`, -1 if there is none.
int FindSensor(const scenario::Scenario& sc, const std::string& name);

/// A wire frame as a scenario frame (stamp_ns = source_time_unix_ns), validated against the
/// spec of the sensor it names.
Checked<sensors::SensorFrame> FrameFromProto(const v1::SensorFrame& msg,
                                             const scenario::Scenario& sc);

/// How far past its limits a joint reading may be (a fraction of the joint's range): encoders
/// overshoot a little; a value beyond is a fault (out_of_range).
inline constexpr double kJointLimitMargin = 0.05;

/// A wire joint state, validated: one finite value per robot joint within its limits (plus
/// kJointLimitMargin of the range), a positive timestamp.
Checked<sensors::JointState> JointStateFromProto(const v1::JointState& msg,
                                                 const scenario::Scenario& sc);

v1::CellLabel ToProto(perception::CellLabel label);
/// "unknown", "free", ... (CellLabel names without prefix, lower case).
std::string LabelName(perception::CellLabel label);

/// A person tracked in the grid's frame 0, published in the cell frame W (floor, z = 0).
v1::TrackedPersonState ToProto(const perception::TrackedPerson& person,
                               const Eigen::Isometry3d& X_W0);

}  // namespace ilot::perceptionsvc
