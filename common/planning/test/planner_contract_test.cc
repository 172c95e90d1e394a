// The contract every Planner implementation keeps (planner.h), one TEST_P over all of them:
// skeleton A* (raw and pulled taut), A* on inflated obstacles, OMPL RRTConnect and PRM.
//   - a found path is collision-free against the grid: every cell it passes (result.cells,
//     consecutive cells neighbours) and every chord of its polyline (ChordMinDistance) is free;
//   - a start or goal in collision is refused with kStartInCollision / kGoalInCollision;
//   - an unreachable goal is reported: kGoalUnreachable (grid planners prove it) or kTimeout
//     (sampling planners cannot prove it);
//   - a stop condition that is already true returns kStopped, and one that becomes true during
//     the search ends it.
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "brute_force_edt.h"
#include "gtest/gtest.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/planning/ompl_planners.h"
#include "ilot/planning/planner.h"

namespace ilot::planning {
namespace {

using skeleton::testing::FillBox;
using skeleton::testing::SeparableEdt;

struct PlannerCase {
  std::string name;
  std::function<std::unique_ptr<Planner>()> make;
  bool proves_unreachable = true;  ///< grid planners; sampling planners time out instead
};

void PrintTo(const PlannerCase& c, std::ostream* os) { *os << c.name; }

GridTopology Topo(std::vector<int> dims, std::vector<bool> periodic = {}) {
  auto t = GridTopology::Create(std::move(dims), std::move(periodic));
  EXPECT_TRUE(t.ok()) << t.status();
  return *t;
}

CSpaceGrid MakeGrid(const GridTopology& t, std::vector<uint8_t> occ) {
  const auto m = SeparableEdt(t, occ);
  return CSpaceGrid{
      .topology = t, .occupancy = std::move(occ), .distance = m.distance, .nearest = m.nearest};
}

// Two walled rooms joined by a door of `door` cells in the wall at row 20, a pillar in each.
CSpaceGrid Rooms(int door) {
  const GridTopology t = Topo({31, 41});
  std::vector<uint8_t> occ(static_cast<size_t>(t.Cells()), 0);
  FillBox(t, occ, {0, 0}, {30, 0});  // outer walls
  FillBox(t, occ, {0, 40}, {30, 40});
  FillBox(t, occ, {0, 0}, {0, 40});
  FillBox(t, occ, {30, 0}, {30, 40});
  FillBox(t, occ, {0, 20}, {30, 20});
  if (door > 0) FillBox(t, occ, {15 - door / 2, 20}, {15 - door / 2 + door - 1, 20}, 0);
  FillBox(t, occ, {12, 8}, {18, 11});
  FillBox(t, occ, {8, 29}, {13, 33});
  return MakeGrid(t, occ);
}

class PlannerContract : public ::testing::TestWithParam<PlannerCase> {};

TEST_P(PlannerContract, FoundPathsAreCollisionFree) {
  const CSpaceGrid g = Rooms(7);
  const GridTopology& t = g.topology;
  auto dut = GetParam().make();
  const std::vector<PlanRequest> requests = {
      {.start = t.Index({4, 4}), .goal = t.Index({26, 36})},
      {.start = t.Index({26, 36}), .goal = t.Index({4, 4})},
      {.start = t.Index({25, 5}), .goal = t.Index({5, 15})},
  };
  for (const PlanRequest& req : requests) {
    const PlanResult r = dut->Plan(g, req);
    ASSERT_EQ(r.status, PlanStatus::kSuccess) << r.detail;
    ASSERT_FALSE(r.cells.empty());
    EXPECT_EQ(r.cells.front(), req.start);
    EXPECT_EQ(r.cells.back(), req.goal);
    for (size_t i = 0; i < r.cells.size(); ++i) {
      EXPECT_EQ(g.occupancy[static_cast<size_t>(r.cells[i])], 0) << "cell " << r.cells[i];
      if (i > 0) {
        const Coord a = t.Coords(r.cells[i - 1]), b = t.Coords(r.cells[i]);
        const Coord d = t.Displacement(a, b);
        for (int k = 0; k < t.Rank(); ++k) EXPECT_LE(std::abs(d[k]), 1) << "cells not neighbours";
      }
    }
    ASSERT_GE(r.joints.size(), 1U);
    // The polyline through the planner's states, cell by cell it touches.
    for (size_t i = 0; i + 1 < r.joints.size(); ++i) {
      EXPECT_GT(ChordMinDistance(g, g.CoordsOf(r.joints[i]), g.CoordsOf(r.joints[i + 1])), 0.0)
          << "segment " << i << " touches an obstacle cell";
    }
    EXPECT_TRUE(r.joints.front().isApprox(g.JointsOfCell(req.start)));
    EXPECT_TRUE(r.joints.back().isApprox(g.JointsOfCell(req.goal)));
    EXPECT_GT(r.min_clearance, 0.0);
    EXPECT_GT(r.length, 0.0);
  }
}

TEST_P(PlannerContract, RefusesStartOrGoalInCollision) {
  const CSpaceGrid g = Rooms(7);
  const GridTopology& t = g.topology;
  auto dut = GetParam().make();
  const int64_t free_cell = t.Index({4, 4}), wall = t.Index({3, 20}), pillar = t.Index({15, 9});
  EXPECT_EQ(dut->Plan(g, {.start = wall, .goal = free_cell}).status, PlanStatus::kStartInCollision);
  EXPECT_EQ(dut->Plan(g, {.start = free_cell, .goal = pillar}).status,
            PlanStatus::kGoalInCollision);
  EXPECT_EQ(dut->Plan(g, {.start = -1, .goal = free_cell}).status, PlanStatus::kInvalidInput);
  EXPECT_EQ(dut->Plan(g, {.start = free_cell, .goal = t.Cells()}).status,
            PlanStatus::kInvalidInput);
}

TEST_P(PlannerContract, ReportsAnUnreachableGoal) {
  const CSpaceGrid g = Rooms(0);  // the wall is closed
  const GridTopology& t = g.topology;
  auto dut = GetParam().make();
  const PlanResult r = dut->Plan(g, {.start = t.Index({4, 4}), .goal = t.Index({26, 36})});
  EXPECT_EQ(r.status,
            GetParam().proves_unreachable ? PlanStatus::kGoalUnreachable : PlanStatus::kTimeout)
      << r.detail;
  EXPECT_TRUE(r.cells.empty());
  EXPECT_FALSE(r.detail.empty());
}

TEST_P(PlannerContract, HonoursAStopConditionThatIsAlreadyTrue) {
  const CSpaceGrid g = Rooms(7);
  const GridTopology& t = g.topology;
  auto dut = GetParam().make();
  std::atomic<int> polls{0};
  const PlanResult r = dut->Plan(
      g, {.start = t.Index({4, 4}), .goal = t.Index({26, 36}), .stop = StopCondition([&polls] {
                                                                 ++polls;
                                                                 return true;
                                                               })});
  EXPECT_EQ(r.status, PlanStatus::kStopped) << r.detail;
  EXPECT_TRUE(r.cells.empty());
  EXPECT_GE(polls.load(), 1);
  // A deadline already passed stops as well.
  const PlanResult late = dut->Plan(
      g,
      {.start = t.Index({4, 4}),
       .goal = t.Index({26, 36}),
       .stop = StopCondition::Deadline(util::RealClock::Instance(),
                                       util::RealClock::Instance().MonotonicNs() - 1'000'000'000)});
  EXPECT_EQ(late.status, PlanStatus::kStopped) << late.detail;
  // The same planner then plans normally again (no state left behind by the stop).
  EXPECT_EQ(dut->Plan(g, {.start = t.Index({4, 4}), .goal = t.Index({26, 36})}).status,
            PlanStatus::kSuccess);
}

TEST_P(PlannerContract, StopsWhenTheConditionBecomesTrueDuringTheSearch) {
  // Closed wall: without the stop, grid planners search the whole room and sampling planners
  // run to their time limit. The condition turns true at its 3rd poll.
  const CSpaceGrid g = Rooms(0);
  const GridTopology& t = g.topology;
  auto dut = GetParam().make();
  std::atomic<int> polls{0};
  const PlanResult r = dut->Plan(g, {.start = t.Index({4, 4}),
                                     .goal = t.Index({26, 36}),
                                     .stop = StopCondition([&polls] { return ++polls >= 3; })});
  EXPECT_EQ(r.status, PlanStatus::kStopped) << r.detail;
  EXPECT_GE(polls.load(), 3);
}

INSTANTIATE_TEST_SUITE_P(
    Planners, PlannerContract,
    ::testing::Values(
        PlannerCase{"skeleton",
                    [] { return std::make_unique<SkeletonAStar>(GridPlannerOptions{}); }},
        PlannerCase{"skeleton_taut",
                    [] {
                      return std::make_unique<SkeletonAStar>(
                          GridPlannerOptions{.shortcut_floor = 4.0});
                    }},
        PlannerCase{"inflated_astar",
                    [] { return std::make_unique<InflatedAStar>(GridPlannerOptions{}); }},
        PlannerCase{"rrt_connect",
                    [] {
                      return std::make_unique<OmplPlanner>(OmplPlannerOptions{
                          .algorithm = OmplAlgorithm::kRrtConnect, .time_limit_s = 0.3});
                    },
                    false},
        PlannerCase{"prm",
                    [] {
                      return std::make_unique<OmplPlanner>(OmplPlannerOptions{
                          .algorithm = OmplAlgorithm::kPrm, .time_limit_s = 0.3});
                    },
                    false}),
    [](const ::testing::TestParamInfo<PlannerCase>& p) { return p.param.name; });

// A deadline follows the injected clock: time that does not move never stops a plan.
TEST(StopCondition, DeadlineFollowsTheInjectedClock) {
  util::SimulatedClock clock;
  const StopCondition dut = StopCondition::Deadline(clock, clock.MonotonicNs() + 100);
  EXPECT_TRUE(dut.Active());
  EXPECT_FALSE(dut());
  clock.AdvanceNs(99);
  EXPECT_FALSE(dut());
  clock.AdvanceNs(1);
  EXPECT_TRUE(dut());
  EXPECT_TRUE(StopCondition().Or(dut)());
  EXPECT_FALSE(StopCondition()());
  EXPECT_FALSE(StopCondition().Active());
}

}  // namespace
}  // namespace ilot::planning
