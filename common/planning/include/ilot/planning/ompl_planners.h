// Sampling-based baselines over the same C-space grid: OMPL RRTConnect or PRM, followed by
// ompl::geometric::PathSimplifier, behind the common Planner interface.
//
//   OmplPlanner dut({.algorithm = OmplAlgorithm::kRrtConnect, .time_limit_s = 0.5});
//   PlanResult r = dut.Plan(grid, {.start = s, .goal = g});
//
// State space, in cell coordinates: a RealVectorStateSpace (bounds = first/last cell centre)
// when no axis is periodic and the weights are uniform; otherwise a compound space of one
// 1-D real space or SO2 (periodic axes, scaled to cells) per axis, whose metric is then the
// weighted L1 sum of per-axis distances (OMPL's compound metric).
// Validity: the nearest cell is free and D > min_clearance; clearance() returns D. A motion is
// valid iff every cell its straight segment touches has D > min_clearance (ChordMinDistance,
// exact: simplified paths never cut the corner of an obstacle cell).
// Determinism: ompl::RNG::setSeed(seed) is called once per process, before any OMPL RNG exists
// (OMPL allows no later reseeding), so a process's sequence of plans is reproducible; the
// first planner's seed wins.
// result.cells: the final path sampled every <= 0.5 cell and rounded (consecutive cells are
// neighbours under Connectivity::kFull); result.joints: the simplified path's states.
#pragma once
#include <cstdint>
#include <string_view>

#include "ilot/planning/planner.h"

namespace ilot::planning {

enum class OmplAlgorithm { kRrtConnect, kPrm };

struct OmplPlannerOptions {
  OmplAlgorithm algorithm = OmplAlgorithm::kRrtConnect;
  double time_limit_s = 1.0;
  uint32_t seed = 1;
  bool simplify = true;
  double min_clearance = 0.0;  ///< states need D > this (weighted cells)
};

class OmplPlanner final : public Planner {
 public:
  explicit OmplPlanner(OmplPlannerOptions options = {});
  [[nodiscard]] std::string_view Name() const override;
  PlanResult Plan(const CSpaceGrid& grid, const PlanRequest& request) override;

 private:
  OmplPlannerOptions options_;
};

}  // namespace ilot::planning
