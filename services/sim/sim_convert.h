// Conversions between the simulator's types and the sensor / controller protos of ilot-sim.
#pragma once
#include <cstdint>

#include "absl/status/statusor.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/v1/controller.pb.h"
#include "ilot/v1/sim.pb.h"

namespace ilot::simsvc {

/// A frame as it goes on the wire; `source_time_unix_ns` = epoch_unix_ns + frame.stamp_ns.
v1::SensorFrame ToProto(const sensors::SensorFrame& frame, const scenario::Scenario& sc,
                        std::int64_t epoch_unix_ns);
v1::JointState ToProto(const sensors::JointState& joints, std::int64_t epoch_unix_ns);

/// InvalidArgument for a qdot that is neither empty nor one finite value per q entry; the
/// simulator checks the rest (joint count, limits, times).
absl::StatusOr<scenario::JointTrajectory> FromProto(const v1::JointTrajectory& trajectory);

/// Ground truth; `epoch_unix_ns` as above.
v1::TruthSnapshot ToProto(const scenario::GroundTruth& truth, const scenario::Scenario& sc,
                          std::int64_t epoch_unix_ns);

}  // namespace ilot::simsvc
