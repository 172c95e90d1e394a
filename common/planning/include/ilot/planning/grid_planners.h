// Grid planners of THESIS-DIGEST.md §5: A* restricted to the delta-medial axis (computed on
// demand, memoised, incrementally invalidated between calls) joined to start and goal by
// gradient ascent on D; and the thesis's baseline, A* on obstacles inflated by delta.
//
//   SkeletonAStar dut({.skeleton = {.delta = 2.0}});
//   PlanResult r = dut.Plan(grid, {.start = s, .goal = g});   // call again after D changes:
//   dut.last_update().invalidated;                             // only stale memo entries go
//
// Search: cost = path length (weighted cells; a step changing k axes costs the weighted
// Euclidean length of the step), heuristic = distance to the goal on the empty lattice
// (generalised octile for kFull with uniform weights, Euclidean otherwise, Manhattan for kAxis),
// consistent, so the path is shortest among admitted cells. Periodic axes wrap.
// Ascent: from a cell, move to the axis neighbour (the thesis's Upsilon) of largest D, never
// revisiting a cell, while D does not decrease, until a target cell (skeleton / D > delta) is
// reached; a strict local maximum off the target, or max_ascent_steps, is kGoalUnreachable.
// Ascent cells may have D <= delta: they are the only admitted cells that may.
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "ilot/planning/planner.h"
#include "ilot/skeleton/delta_medial_axis.h"

namespace ilot::planning {

enum class Connectivity {
  kAxis,  ///< 2N neighbours
  kFull,  ///< 3^N - 1 neighbours (diagonal steps)
};

/// All neighbours of `cell` under `connectivity` (periodic axes wrap), in a fixed order.
std::vector<int64_t> Neighbours(const GridTopology& topology, int64_t cell,
                                Connectivity connectivity);

struct GridPlannerOptions {
  skeleton::SkeletonOptions skeleton{};  ///< delta (also the inflation radius of InflatedAStar)
  Connectivity connectivity = Connectivity::kFull;
  int max_ascent_steps = 1000;
  /// Skeleton planner: > 0 pulls the skeleton path taut (ShortcutAboveClearance) with this
  /// floor, weighted cells; the speed modulation's saturation clearance (cap / lambda)^2 keeps
  /// every chord as fast as the skeleton stretch it replaces. 0 = the raw skeleton path.
  double shortcut_floor = 0.0;
};

namespace internal {
class SearchWorkspace;
}

class SkeletonAStar final : public Planner {
 public:
  explicit SkeletonAStar(GridPlannerOptions options = {});
  ~SkeletonAStar() override;
  [[nodiscard]] std::string_view Name() const override { return "skeleton_astar"; }
  PlanResult Plan(const CSpaceGrid& grid, const PlanRequest& request) override;

  /// Memo changes made by the last Plan() (all zero when the skeleton was rebuilt).
  [[nodiscard]] const skeleton::UpdateStats& last_update() const { return last_update_; }
  /// True when the last Plan() built the skeleton memo from scratch.
  [[nodiscard]] bool last_rebuilt() const { return last_rebuilt_; }
  /// The memoised skeleton of the last planned grid, or nullptr.
  [[nodiscard]] skeleton::DeltaMedialAxis* skeleton() { return dma_ ? &*dma_ : nullptr; }

 private:
  GridPlannerOptions options_;
  std::optional<skeleton::DeltaMedialAxis> dma_;
  skeleton::UpdateStats last_update_{};
  bool last_rebuilt_ = false;
  std::unique_ptr<internal::SearchWorkspace> ws_;
};

class InflatedAStar final : public Planner {
 public:
  explicit InflatedAStar(GridPlannerOptions options = {});
  ~InflatedAStar() override;
  [[nodiscard]] std::string_view Name() const override { return "inflated_astar"; }
  /// Cells with D <= delta are blocked, except the ascent chains leaving start and goal.
  PlanResult Plan(const CSpaceGrid& grid, const PlanRequest& request) override;

 private:
  GridPlannerOptions options_;
  std::unique_ptr<internal::SearchWorkspace> ws_;
};

}  // namespace ilot::planning
