// The offline planning pipeline shared by `ilotctl plan` and the planning benchmarks: a static
// scene is voxelised into the LUT's workspace grid, projected into C-space (cspace::
// CSpaceProjection over a LUT file, or over a CellProjector evaluated on demand when there is no
// LUT), turned into distance maps (D, D_human, D_adapt = min(D, D_human / k_h), periodic axes
// from the robot's C-space), planned on by one of the ilot planners, densified, time-parametrised
// with distance-based speed modulation and measured (C-space and workspace clearance).
//
//   auto dut = OfflinePipeline::Create(*RobotModel::Load("robots/abb-irb910sc-2d.yaml"), {}, "");
//   dut->SetScene(*Scene::Load("scenes/scara-clutter.yaml"), /*k_h=*/1.5);
//   auto report = dut->Plan(StartRad, GoalRad, {.planner = "skeleton", .delta = 2});
//   std::cout << ReportJson(*report, /*waypoints=*/true);
//
// Units: joint values in rad (m for prismatic); D in C-cells; times in s, plan_ms in ms.
// Threading: one instance per thread.
#pragma once
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/cspace/cspace_projection.h"
#include "ilot/maps/cspace_maps.h"
#include "ilot/planning/planner.h"
#include "ilot/robot/robot_model.h"
#include "ilot/scene/scene.h"
#include "ilot/scene/workspace_clearance.h"
#include "ilot/trajectory/trajectory.h"

namespace ilot::scene {

/// Joint values of the planning axes from user units: degrees for revolute joints, metres for
/// prismatic ones. @returns InvalidArgument on a wrong count.
absl::StatusOr<Eigen::VectorXd> PlanningJointsFromUser(const robot::RobotModel& robot,
                                                       const std::vector<double>& values);
struct PlanOptions {
  std::string planner = "skeleton";  ///< skeleton | astar-inflated | rrtconnect | prm
  double delta = 2.0;                ///< skeleton margin / inflation radius, C-cells
  double sampling_time_s = 1.0;      ///< rrtconnect / prm time limit
  uint32_t seed = 1;
  bool simplify = true;  ///< OMPL path simplification
  /// Skeleton planner: pull the skeleton path taut where that costs no speed
  /// (planning::ShortcutAboveClearance at the saturation clearance (collaborative_max / lambda)^2).
  /// The rule holds on the final trajectory: the raw skeleton path is smoothed and timed too,
  /// and kept instead if it is faster (PlanReport::taut).
  bool taut = true;
  // Speed modulation (the same for every planner): qdot_max = lambda sqrt(D), capped.
  double lambda = 0.5;              ///< rad/s per sqrt(C-cell)
  double d_secu = 1.0;              ///< C-cells: no motion closer than this
  double collaborative_max = 1.5;   ///< rad/s per joint
  double max_velocity = 3.0;        ///< rad/s per joint (m/s for prismatic)
  double max_acceleration = 20.0;   ///< rad/s^2 per joint
  bool workspace_clearance = true;  ///< compute cum_clearance_ws_m (FCL, the costly metric)
  /// Smoothing (the same for every planner): a cubic B-spline whose control points are taken
  /// every smooth_cells C-cells along the path, kept only if it stays at D >= d_secu; 0 = off.
  /// Grid paths are staircases whose every corner would otherwise cost an acceleration limit.
  double smooth_cells = 2.0;
};

struct PlanReport {
  std::string planner;
  bool found = false;
  std::string reason;  ///< "SUCCESS" or the status and its detail
  planning::PlanResult result;
  trajectory::Path path;  ///< driven joint path: densified (and smoothed), timed and measured
  bool smoothed = false;  ///< the B-spline was kept
  /// Skeleton planner with PlanOptions::taut: true if the pulled-taut path was kept, false if
  /// the raw skeleton path, smoothed and timed the same way, was faster (it is then the one in
  /// `result` and `path`). False for the other planners.
  bool taut = false;
  trajectory::TimedTrajectory trajectory;
  double length_rad = 0;  ///< joint-space length of the path
  double travel_time_s = 0;
  double min_clearance_cells = 0, cum_clearance_cspace = 0;  ///< of D_adapt along `path`, C-cells
  double min_clearance_ws_m = 0, cum_clearance_ws_m = 0;     ///< robot bodies to obstacles
  double plan_ms = 0;                                        ///< wall time of the planner's Plan()
};

/// One JSON object (no newline): found, reason, waypoints (if asked: q in the user's units — deg
/// / m — with t and qdot), length_rad, clearances, travel_time_s, plan_ms and diagnostics.
std::string ReportJson(const PlanReport& report, const robot::RobotModel& robot, bool waypoints);

class OfflinePipeline {
 public:
  /// `grid`: the workspace grid (default: the LUT's, else the robot's reference grid).
  /// `lut_path`: a LUT of this robot (all bodies) — empty: project cells on demand.
  static absl::StatusOr<OfflinePipeline> Create(robot::RobotModel robot,
                                                std::optional<grid::WorkspaceGrid> grid,
                                                const std::string& lut_path);

  /// Voxelises, projects and computes the maps. Replaces the previous scene.
  absl::Status SetScene(Scene scene, double k_h);
  /// Plans from start to goal (joint values in rad/m) on the current maps.
  absl::StatusOr<PlanReport> Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                  const PlanOptions& options);
  /// Full delta-medial axis of the current maps (1 = on it), for drawing.
  [[nodiscard]] absl::StatusOr<std::vector<uint8_t>> Skeleton(double delta) const;

  [[nodiscard]] const robot::RobotModel& robot() const { return *robot_; }
  [[nodiscard]] const grid::WorkspaceGrid& grid() const { return projection_->grid(); }
  [[nodiscard]] const Scene& scene() const { return scene_; }
  [[nodiscard]] const maps::CSpaceMaps& maps() const { return maps_; }
  [[nodiscard]] const std::vector<uint8_t>& labels() const { return labels_; }
  [[nodiscard]] std::span<const uint8_t> obstacle() const { return projection_->obstacle(); }
  [[nodiscard]] std::span<const uint8_t> human() const { return projection_->human(); }
  [[nodiscard]] const char* lut_kind() const { return source_->kind(); }
  struct Timing {
    double voxelize_ms = 0, project_ms = 0, maps_ms = 0;
  };
  [[nodiscard]] const Timing& timing() const { return timing_; }

 private:
  OfflinePipeline() = default;
  planning::Planner& PlannerFor(const PlanOptions& options);
  /// A planner's states between exact start and goal, densified, smoothed (PlanOptions::
  /// smooth_cells) and time-parametrised with the speed modulation.
  struct Driven {
    absl::Status status;
    trajectory::Path path;
    bool smoothed = false;
    trajectory::TimedTrajectory trajectory;
    double travel_time_s = 0;
  };
  Driven Drive(const Eigen::VectorXd& start, const std::vector<Eigen::VectorXd>& states,
               const Eigen::VectorXd& goal, const PlanOptions& options) const;
  /// a reaches its goal where b stops early, or both do alike and a takes less time.
  static bool Faster(const Driven& a, const Driven& b);

  std::unique_ptr<robot::RobotModel> robot_;
  std::shared_ptr<cspace::RunSource> source_;
  std::unique_ptr<cspace::CSpaceProjection> projection_;
  Scene scene_;
  std::unique_ptr<WorkspaceClearance> clearance_;
  std::vector<uint8_t> labels_;
  maps::CSpaceMaps maps_;
  std::map<std::string, std::unique_ptr<planning::Planner>> planners_;
  Timing timing_;
};

}  // namespace ilot::scene
