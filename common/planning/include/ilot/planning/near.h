// Planning next to surfaces (issue 14): a grid planner for the free C-space, and exact-checked
// straight motions (ExactChecker) for the last centimetres the C-space grid cannot see.
//
//   - Start / goal in a C-obstacle cell: when the exact configuration is clear by
//     NearOptions::margin_m, it is joined by a straight joint-space segment (exact-checked at
//     connect_margin_m) to the nearest free C-cell whose segment passes, and the grid plan
//     starts / ends there (a free cell from which the grid has no path is given up for the
//     next one, max_plans in all); the
//     connecting segment is driven at reduced speed (speed_scale). A configuration whose exact
//     clearance is below the margin is still refused (kStartInCollision / kGoalInCollision,
//     with the clearance in the detail).
//   - Approach and retreat: the pre-grasp pose is `distance_m` back from the station along the
//     approach direction; the tool point moves on the straight Cartesian line to the station
//     (exact-checked at approach_margin_m, collaborative speed) and back along it for the retreat
//     (checked with the retreat checker: the grasped part attached after a pick).
//
//   ExactChecker exact(robot);  exact.SetCells(ws_grid, labels);  exact.SetStatic(table);
//   SkeletonAStar grid_planner({.skeleton = {.delta = 2.0}});
//   NearPlan p = PlanNear(grid_planner, maps.grid, exact, q_now, q_goal, {});
//   for (const NearSegment& s : p.segments) Drive(s.joints, s.speed_scale);
//
// "Free" C-cell: occupancy 0 and D > 0 (what every ilot planner accepts as a start or goal).
// Candidates are the free cells within a growing Chebyshev radius (max_radius_cells), tried
// nearest first (joint-space distance to the exact configuration), at most max_candidates.
// Configurations are planning joints (the grid's axes); the other (wrist) joints take the
// ExactChecker's wrist values (ExactChecker::SetWrist: a station's own) all along the plan.
// Units: joints rad (m), clearances m (exact) or C-cells (grid D).
#pragma once
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "Eigen/Core"
#include "ilot/planning/exact_check.h"
#include "ilot/planning/planner.h"

namespace ilot::planning {

enum class SegmentKind { kConnectStart, kGrid, kConnectGoal, kApproach, kRetreat };
std::string_view SegmentKindName(SegmentKind kind);

struct NearOptions {
  double margin_m = 0.02;             ///< exact clearance a start / goal needs to be connected
  double connect_margin_m = 0.01;     ///< exact clearance of the connecting segment (reduced speed)
  double approach_margin_m = 0.005;   ///< exact clearance of approach and retreat lines
  int max_candidates = 64;            ///< free cells tried per end
  int max_radius_cells = 10;          ///< Chebyshev search radius around the exact configuration
  double connect_speed_scale = 0.25;  ///< connecting segments: share of the nominal speed
  double approach_speed_scale = 0.5;  ///< approach / retreat: share of the collaborative speed
  /// Grid path edges with an end at D < this (C-cells: the ascent chains and any stretch near
  /// an obstacle, where the C-space margin delta does not hold) are exact-checked at
  /// connect_margin_m; a failing edge gives the connecting cells up like an unreachable plan.
  /// <= 0: no grid edge is checked.
  double grid_check_below_cells = 3.0;
  /// A grid plan that finds no path from a connected cell (a pocket of free C-space) is tried
  /// again from the next connecting cells, at most this many plans in all.
  int max_plans = 3;
};

struct NearSegment {
  SegmentKind kind = SegmentKind::kGrid;
  std::vector<Eigen::VectorXd> joints{};  ///< planning joints, first = previous segment's last
  /// Exact clearance lower bound (connect, approach, retreat), m; grid segments: over the
  /// edges near obstacles that were checked (NearOptions::grid_check_below_cells), +inf if none
  /// (elsewhere their margin is the C-space's delta).
  double min_clearance_m = 0.0;
  double min_clearance_cells = 0.0;  ///< grid segments: min D along the path, C-cells
  double speed_scale = 1.0;          ///< share of the nominal (speed-modulated) speed
};

struct NearPlan {
  PlanStatus status = PlanStatus::kInvalidInput;
  std::string detail{};
  std::vector<NearSegment> segments{};
  PlanResult grid{};  ///< the grid planner's result (between the connected cells)
  bool start_connected = false, goal_connected = false;
  double start_clearance_m = 0.0, goal_clearance_m = 0.0;  ///< exact, when checked
  int candidates_tried = 0;
  double plan_time_s = 0.0;  ///< everything, exact checks included
  /// All waypoints of all segments, consecutive duplicates removed.
  [[nodiscard]] std::vector<Eigen::VectorXd> Joints() const;
};

/// Plans start -> goal (planning joints) through `grid` with `planner`, connecting exact
/// configurations that lie in C-obstacle cells (see the header comment). Never throws.
NearPlan PlanNear(Planner& planner, const CSpaceGrid& grid, const ExactChecker& exact,
                  const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                  const NearOptions& options = {}, const StopCondition& stop = {},
                  const util::Clock& clock = util::RealClock::Instance());

/// An approach declared by a station: the tool point arrives at the station moving along
/// `direction_0` (base frame, normalised here), the last `distance_m` in a straight line.
struct Approach {
  Eigen::Vector3d direction_0 = Eigen::Vector3d(0, 0, -1);
  double distance_m = 0.10;
};

struct ApproachPlan {
  bool ok = false;
  std::string detail{};
  Eigen::VectorXd pre_grasp{};  ///< planning joints, distance_m back from the station
  NearSegment approach{}, retreat{};
};

/// The straight approach pre-grasp -> station and the retreat station -> pre-grasp, each
/// exact-checked at options.approach_margin_m (`retreat_exact`: the checker with the grasped
/// part attached, or released, as the retreat carries it). @returns ok = false with the
/// reason when the direction or distance is not valid, the IK cannot follow the line or a
/// line comes too close.
ApproachPlan PlanApproach(const ExactChecker& approach_exact, const ExactChecker& retreat_exact,
                          const Eigen::VectorXd& station, const Approach& approach,
                          const NearOptions& options = {});

/// A pick or place: the grid plan (with connections) from start to the station's pre-grasp,
/// then the approach. The retreat is in `retreat` (run it after the grasp / release).
struct StationPlan {
  NearPlan plan{};  ///< its segments end with the approach when status == kSuccess
  ApproachPlan approach{};
};
StationPlan PlanToStation(Planner& planner, const CSpaceGrid& grid, const ExactChecker& exact,
                          const ExactChecker& retreat_exact, const Eigen::VectorXd& start,
                          const Eigen::VectorXd& station, const std::optional<Approach>& approach,
                          const NearOptions& options = {}, const StopCondition& stop = {},
                          const util::Clock& clock = util::RealClock::Instance());

}  // namespace ilot::planning
