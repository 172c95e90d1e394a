// The perception side of a scenario: a SemanticGrid with the scenario's grid, its ToF cameras
// and LiDARs registered, the background cells loaded from the scenario's background solids,
// fed with SensorBundles (live from CellSimulator or replayed from a rawlog) — the same code
// path for both, so a replay drives perception exactly like the live run.
// Frame: the grid is robot-centred, axis-aligned in the robot base frame 0 (the LUT's frame;
// X_W0 = Scenario::X_W0()). Everything the grid sees is expressed in frame 0: the sensor poses
// (X_0C = X_W0^-1 X_WC), the background, the robot volumes. The grid is Scenario::grid, whose
// origin_0 is in frame 0; the perception library calls its one frame W, so what the grid reports
// with a "_W" suffix (people's position_W, last_legs_W) is in frame 0 too. The base must
// stand upright (rotated about the vertical only); GridParams::floor_z_m is set to the floor's
// height in frame 0 (minus the base height), so person heights stay heights above the floor.
//   auto rig = PerceptionRig::Create(scenario);
//   for (const sensors::SensorBundle& b : sim->Step(0.05)) {
//     absl::StatusOr<std::optional<perception::GridUpdate>> up = (*rig)->Feed(b);
//   }
// Not thread-safe (one Feed at a time), like the grid.
#pragma once
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/perception/semantic_grid.h"
#include "ilot/scenario/scenario.h"
#include "ilot/sensors/sensor_frame.h"

namespace ilot::scenario {

struct GroundTruth;  // cell_simulator.h: the rig takes sensor frames, not the simulator

/// Robot collision shapes as perception bounding capsules, in the shapes' frame: spheres and
/// capsules as they are, a cylinder as the capsule of its axis, a box as 1-4 capsules along its
/// longest axis side by side along the middle one (k = ceil(middle / shortest half-extent), of
/// radius hypot(shortest, middle / k)): they enclose the box and stick out by at most their
/// radius at its ends. The grid adds GridParams::robot_margin_m (robots/README.md).
std::vector<perception::Capsule> RobotCapsules(const std::vector<robot::Shape>& shapes);

/// The robot as its LUT sees it at the C-cell of configuration q (full vector): the bodies and
/// envelopes the LUT projects (RobotModel::PlanningWorldShapes) at the C-cell's centre
/// (RobotModel::CellCentreConfig), as capsules in the grid's frame (robot base frame 0), each
/// inflated by the grid cell's circumradius: every workspace cell whose LUT entry holds that
/// C-cell has its centre inside (the LUT's own test). Perception's FrameInput::robot_cspace_W.
std::vector<perception::Capsule> RobotCSpaceCapsules0(const Scenario& scenario,
                                                      const grid::WorkspaceGrid& spec,
                                                      std::span<const double> q);

/// Ground-truth human capsules in the grid's frame (robot base frame 0), to compare with it.
std::vector<perception::Capsule> HumanCapsules0(const Scenario& scenario, const GroundTruth& truth);

/// Background cells: centres (frame 0, tested against the W-frame solids) within `inflate_cells`
/// cells of a background solid (default 2.6: surfaces seen at grazing angles thicken by about two
/// cells, see semantic_grid.h). `robot_body`: of the solids marked robot_body instead (the
/// robot's own fixed structure, labelled robot).
std::vector<std::uint32_t> BackgroundCells(const Scenario& scenario,
                                           const grid::WorkspaceGrid& spec,
                                           double inflate_cells = 2.6, bool robot_body = false);

class PerceptionRig {
 public:
  static absl::StatusOr<std::unique_ptr<PerceptionRig>> Create(const Scenario& scenario,
                                                               perception::GridParams params = {});

  /// Keeps the bundle's joint state; when it holds depth or scan frames, fuses them (with the
  /// registered RGB image for colour, the robot volumes at the latest joint state) and
  /// returns the update; nullopt when there was nothing to fuse. Errors: a frame for a sensor
  /// index the scenario does not have, a kind mismatch, a wrong joint count, or the grid's own
  /// validation (size, time order). The grid is left untouched on error.
  absl::StatusOr<std::optional<perception::GridUpdate>> Feed(const sensors::SensorBundle& bundle);

  perception::SemanticGrid& grid() { return *grid_; }
  const perception::SemanticGrid& grid() const { return *grid_; }
  /// Grid camera / LiDAR id of a scenario sensor, -1 for RGB cameras.
  int grid_sensor(int sensor) const { return grid_id_[static_cast<std::size_t>(sensor)]; }
  /// Pose of the grid's frame (robot base frame 0) in the cell W, and its inverse.
  const Eigen::Isometry3d& X_W0() const { return X_W0_; }
  const Eigen::Isometry3d& X_0W() const { return X_0W_; }

 private:
  explicit PerceptionRig(const Scenario& scenario, perception::GridParams params);

  Scenario scenario_;
  Eigen::Isometry3d X_W0_, X_0W_;
  std::unique_ptr<perception::SemanticGrid> grid_;
  std::vector<int> grid_id_;
  std::optional<sensors::JointState> joints_;
};

}  // namespace ilot::scenario
