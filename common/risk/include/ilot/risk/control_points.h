// Positions and velocities of a robot's control points (the robot file's safety.control_points)
// from a joint state, by forward kinematics, in the robot base frame 0 (the frame of the
// semantic grid and of perception's people).
//   std::vector<ControlPointState> cps = ControlPointStates(robot, q, qdot);
#pragma once
#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "ilot/robot/robot_model.h"

namespace ilot::risk {

struct ControlPointState {
  const robot::ControlPoint* point = nullptr;  ///< in the robot model (name, radius)
  Eigen::Vector3d p_0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_0 = Eigen::Vector3d::Zero();  ///< m/s
};

/// `q` full joint vector; `qdot` empty (velocities 0) or one per joint. Velocities are the
/// central difference of the positions along qdot (exact to O(h^2) with h = 1e-4 s).
/// Precondition (checked by the callers that take external input): sizes match the robot.
std::vector<ControlPointState> ControlPointStates(const robot::RobotModel& robot,
                                                  std::span<const double> q,
                                                  std::span<const double> qdot = {});

}  // namespace ilot::risk
