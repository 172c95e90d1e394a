// Workspace clearance of a robot configuration: the minimum Euclidean distance (metres) between
// the robot's real bodies (RobotModel::WorldShapes, envelopes excluded) and a scene's objects
// (exact primitive distances through FCL), and its integral along a path.
//
//   WorkspaceClearance dut(robot, scene, {.humans = false});
//   double d_m = dut.MinDistance(q_planning);                      // 0 in contact
//   double cum = dut.Cumulative(path, period);                     // integral over s in [0, 1]
// Thread-safety: const methods are reentrant.
#pragma once
#include <memory>
#include <span>
#include <vector>

#include "Eigen/Core"
#include "ilot/robot/robot_model.h"
#include "ilot/scene/scene.h"

namespace ilot::scene {

struct ClearanceOptions {
  bool obstacles = true;  ///< measure to obstacle objects
  bool humans = false;    ///< measure to human objects
};

struct PathClearance {
  double min_m = 0;         ///< minimum along the path
  double cumulative_m = 0;  ///< integral_0^1 d(s) ds, s = joint-space arc length / path length
};

class WorkspaceClearance {
 public:
  WorkspaceClearance(const robot::RobotModel& robot, const Scene& scene,
                     ClearanceOptions options = {});
  ~WorkspaceClearance();
  WorkspaceClearance(WorkspaceClearance&&) noexcept;
  WorkspaceClearance& operator=(WorkspaceClearance&&) noexcept;

  /// Distance at planning configuration q (one value per planning axis); +inf without objects.
  [[nodiscard]] double MinDistance(const Eigen::VectorXd& q_planning) const;
  /// Trapezoid integral of MinDistance over normalised joint-space arc length (differences taken
  /// the short way on axes with period[i] > 0). A single point gives its own distance.
  [[nodiscard]] PathClearance Along(std::span<const Eigen::VectorXd> path,
                                    const std::vector<double>& period = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ilot::scene
