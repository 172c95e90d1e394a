// The one interface of every ilot C-space planner (skeleton A*, inflated-obstacle A*, OMPL
// RRTConnect and PRM baselines) and its common result. Expected outcomes are values
// (PlanStatus, OMPL style); nothing throws.
//
//   SkeletonAStar dut({.skeleton = {.delta = 2.0}});
//   PlanResult r = dut.Plan(grid, {.start = s, .goal = g});
//   if (r.status == PlanStatus::kSuccess) Follow(r.joints);
//
// Threading: a Planner keeps workspaces (and, for the skeleton planner, the skeleton memo)
// between calls: one instance per thread.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "Eigen/Core"
#include "ilot/planning/cspace_grid.h"

namespace ilot::planning {

enum class PlanStatus {
  kSuccess,
  kInvalidInput,      ///< bad grid (sizes) or start/goal outside it
  kStartInCollision,  ///< start cell is a C-obstacle
  kGoalInCollision,   ///< goal cell is a C-obstacle
  kGoalUnreachable,   ///< no path (for the skeleton planner: on the skeleton at this delta)
  kTimeout,           ///< sampling planners only: no solution within the time limit
};
std::string_view PlanStatusName(PlanStatus status);

struct PlanRequest {
  int64_t start = -1;  ///< flat cell index
  int64_t goal = -1;
};

struct PlanResult {
  PlanStatus status = PlanStatus::kInvalidInput;
  std::string detail{};          ///< human-readable reason on failure
  std::vector<int64_t> cells{};  ///< path as cells, start first; consecutive cells are neighbours
  std::vector<Eigen::VectorXd> joints{};  ///< path as joint values (cell centres or planner states)
  double length = 0.0;                    ///< weighted cells (see EvaluatePath)
  double min_clearance = 0.0;             ///< min D along the path
  double cumulative_clearance = 0.0;      ///< D_cumul = integral_0^1 D(t) dt
  double plan_time_s = 0.0;               ///< wall time of Plan()
  // Diagnostics.
  std::vector<int64_t> start_ascent{};  ///< grid planners: gradient-ascent chain from the start
  std::vector<int64_t> goal_ascent{};   ///< grid planners: chain from the goal (goal first)
  int64_t expanded = 0;                 ///< grid planners: A* expansions
  int64_t skeleton_evaluations = 0;     ///< skeleton planner: cells evaluated (memo misses)
};

class Planner {
 public:
  virtual ~Planner() = default;
  [[nodiscard]] virtual std::string_view Name() const = 0;
  /// Plans from request.start to request.goal on `grid`. Never throws.
  virtual PlanResult Plan(const CSpaceGrid& grid, const PlanRequest& request) = 0;
};

/// Shared input checks: kInvalidInput, kStartInCollision, kGoalInCollision or kSuccess.
PlanStatus CheckRequest(const CSpaceGrid& grid, const PlanRequest& request, std::string* detail);

/// Fills joints and the path metrics of `result` from result.cells.
void FinishGridPath(const CSpaceGrid& grid, PlanResult& result);

/// Fills cells (dense samples <= 0.5 cell per axis, rounded, consecutive duplicates removed),
/// joints and the path metrics of `result` from the polyline `pts`.
void FinishPolylinePath(const CSpaceGrid& grid, std::span<const CellPoint> pts, PlanResult& result);

/// Pulls a path taut without slowing it down or bringing it closer to obstacles than needed.
/// Time model: each joint moves at up to v(D) = lambda sqrt(min(D, floor)), so a piece of path
/// takes (its largest joint displacement) / v(D). Greedily, from each kept point, jumps to the
/// farthest later point whose straight chord (minimal image on periodic axes) saves >= 0.5 % of
/// the time of the stretch it replaces and keeps, on every cell it touches (ChordMinDistance),
///   D >= min(floor, min D of that stretch);
/// passes from both ends, the faster wins, repeated on the resampled result while it gains.
/// With floor = the clearance at which the speed modulation saturates, (cap / lambda)^2, the
/// chord is never nearer than floor to an obstacle where the stretch was farther, and never
/// slower. floor <= 0 returns `path` unchanged.
std::vector<CellPoint> ShortcutAboveClearance(const CSpaceGrid& grid,
                                              std::span<const CellPoint> path, double floor);

}  // namespace ilot::planning
