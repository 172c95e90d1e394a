// Position inverse kinematics over the planning joints: finds q_planning such that the robot's
// tool point (the wrist centre in envelope mode, the flange origin in fixed mode) reaches a
// target position in the base frame. Damped least squares on a numerical Jacobian, within the
// joint limits, with deterministic restarts (seeded): a named Cartesian pose of a mission
// becomes a C-space goal.
//   auto q = ilot::robot::SolvePositionIk(robot, {0.6, -0.2, 0.1}, seed_q);
#pragma once
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/robot/robot_model.h"

namespace ilot::robot {

struct IkOptions {
  double tolerance_m = 1e-4;
  int iterations = 200;
  int restarts = 32;
  uint32_t seed = 1;
};

/// The tool point in the base frame (frame 0) at planning configuration q.
Eigen::Vector3d ToolPoint(const RobotModel& robot, const std::vector<double>& q_planning);

/// @returns NotFound when no configuration within the limits reaches the target within
/// tolerance (e.g. out of reach), with the best residual in the message.
absl::StatusOr<std::vector<double>> SolvePositionIk(const RobotModel& robot,
                                                    const Eigen::Vector3d& target_0,
                                                    const std::vector<double>& seed_q = {},
                                                    const IkOptions& options = {});

}  // namespace ilot::robot
