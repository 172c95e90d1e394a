#include "ilot/replan/replanner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace ilot::replan {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

robot::RobotModel Scara() {
  auto m = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  EXPECT_TRUE(m.ok()) << m.status();
  return *std::move(m);
}

// SCARA planning joints from degrees.
Eigen::VectorXd Deg(double q0, double q1) {
  Eigen::VectorXd q(2);
  q << q0 * kDeg, q1 * kDeg;
  return q;
}

// C-space obstacle: a disc of radius r cells around (c0, c1) on the SCARA's 140 x 150 grid.
std::vector<uint8_t> Disc(const robot::RobotModel& robot, int c0, int c1, int r) {
  const auto dims = robot.CSpaceDims();
  std::vector<uint8_t> occ(static_cast<size_t>(robot.CSpaceCells()), 0);
  for (int i = 0; i < dims[0]; ++i) {
    for (int j = 0; j < dims[1]; ++j) {
      if ((i - c0) * (i - c0) + (j - c1) * (j - c1) <= r * r)
        occ[static_cast<size_t>(i * dims[1] + j)] = 1;
    }
  }
  return occ;
}

TEST(Replanner, PlansAroundObstaclesFusesAndStopsWhenBlocked) {
  const auto robot = Scara();
  auto dut = Replanner::Create(robot, {});
  ASSERT_TRUE(dut.ok()) << dut.status();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  // An obstacle in the middle of the straight line from start to goal (cells ~ (70, 75)).
  const auto obstacle = Disc(robot, 70, 75, 12);
  ASSERT_TRUE(dut->Update(obstacle, none).ok());
  const Eigen::VectorXd start = Deg(-60, -60), goal = Deg(60, 60);
  const ReplanResult r = dut->Replan(start, goal);
  ASSERT_EQ(r.status, planning::PlanStatus::kSuccess) << r.reason;
  ASSERT_GE(r.trajectory.waypoints.size(), 3u);
  EXPECT_TRUE((r.trajectory.waypoints.front().q - start).norm() < 1e-9);
  EXPECT_LT((r.trajectory.waypoints.back().q - goal).norm(), 1e-9);
  double t = -1;
  for (size_t i = 0; i < r.trajectory.waypoints.size(); ++i) {
    const auto& w = r.trajectory.waypoints[i];
    EXPECT_GT(w.t, t);
    t = w.t;
    EXPECT_GT(r.clearance[i], 0.0) << "waypoint " << i << " in collision";
    EXPECT_LE(w.qdot.cwiseAbs().maxCoeff(), 1.0 + 1e-9);  // collaborative cap
  }
  EXPECT_FALSE(r.fused);
  // A small change: the new plan is blended with the remainder of the current one.
  auto moved = Disc(robot, 72, 76, 12);
  ASSERT_TRUE(dut->Update(moved, none).ok());
  const Eigen::VectorXd now = r.trajectory.waypoints[2].q;
  const ReplanResult again = dut->Replan(now, goal);
  ASSERT_EQ(again.status, planning::PlanStatus::kSuccess) << again.reason;
  EXPECT_TRUE(again.fused);
  EXPECT_LT((again.trajectory.waypoints.front().q - now).norm(), 1e-9);
  // A human around the robot's current configuration: no plan, the robot stays where it is.
  const auto human = Disc(
      robot,
      static_cast<int>(std::lround((now[0] - robot.axes()[0].min) / robot.axes()[0].step - 0.5)),
      static_cast<int>(std::lround((now[1] - robot.axes()[1].min) / robot.axes()[1].step - 0.5)),
      3);
  ASSERT_TRUE(dut->Update(moved, human).ok());
  const ReplanResult blocked = dut->Replan(now, goal);
  EXPECT_EQ(blocked.status, planning::PlanStatus::kStartInCollision);
  ASSERT_EQ(blocked.trajectory.waypoints.size(), 1u);
  EXPECT_LT((blocked.trajectory.waypoints[0].q - now).norm(), 1e-12);
  EXPECT_EQ(blocked.trajectory.waypoints[0].qdot.norm(), 0.0);
}

// The C-cell (i, j) of SCARA joints, and back (its centre).
std::pair<int, int> CellOf(const robot::RobotModel& robot, const Eigen::VectorXd& q) {
  return {static_cast<int>(std::floor((q[0] - robot.axes()[0].min) / robot.axes()[0].step)),
          static_cast<int>(std::floor((q[1] - robot.axes()[1].min) / robot.axes()[1].step))};
}

// A goal whose C-cell is a C-obstacle but has a clear cell within goal_detour_cells: the robot
// is brought to that nearest clear cell (status kGoalInCollision, the detour in the reason, the
// trajectory ends clear of obstacles); deeper inside, or with the detour off, it stays.
TEST(Replanner, AGoalInACObstacleIsApproachedToTheNearestClearCell) {
  const auto robot = Scara();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  const Eigen::VectorXd start = Deg(-60, -60), goal = Deg(60, 60);
  const auto [gi, gj] = CellOf(robot, goal);
  const auto small = Disc(robot, gi, gj, 1);  // the goal cell and its 4 neighbours
  auto dut = Replanner::Create(robot, {});
  ASSERT_TRUE(dut.ok()) << dut.status();
  ASSERT_TRUE(dut->Update(small, none).ok());
  const ReplanResult r = dut->Replan(start, goal);
  EXPECT_EQ(r.status, planning::PlanStatus::kGoalInCollision) << r.reason;
  EXPECT_NE(r.reason.find("approaching the nearest clear C-cell"), std::string::npos) << r.reason;
  ASSERT_GE(r.trajectory.waypoints.size(), 3u);
  const Eigen::VectorXd end = r.trajectory.waypoints.back().q;
  const auto [ei, ej] = CellOf(robot, end);
  EXPECT_EQ(small[static_cast<size_t>(ei * robot.CSpaceDims()[1] + ej)], 0) << "ends clear";
  EXPECT_LE(std::hypot(ei - gi, ej - gj), 3.0 + 1e-9);
  for (double c : r.clearance) EXPECT_GT(c, 0.0);
  // Deep inside a large obstacle (the nearest clear cell 8 cells away): refused, stays.
  ASSERT_TRUE(dut->Update(Disc(robot, gi, gj, 8), none).ok());
  const ReplanResult deep = dut->Replan(start, goal);
  EXPECT_EQ(deep.status, planning::PlanStatus::kGoalInCollision);
  ASSERT_EQ(deep.trajectory.waypoints.size(), 1u);
  // Detour off: the small obstacle is refused as by any planner.
  auto strict = Replanner::Create(robot, {.goal_detour_cells = 0});
  ASSERT_TRUE(strict.ok());
  ASSERT_TRUE(strict->Update(small, none).ok());
  const ReplanResult refused = strict->Replan(start, goal);
  EXPECT_EQ(refused.status, planning::PlanStatus::kGoalInCollision);
  EXPECT_EQ(refused.trajectory.waypoints.size(), 1u);
}

// Replanning at sensor rate from a robot on its way out of its C-cell: the new trajectory does
// not lead back to that cell's centre first (it would hold the robot there), it goes on.
TEST(Replanner, ARobotLeavingItsCellIsNotSentBackToItsCentre) {
  const auto robot = Scara();
  auto dut = Replanner::Create(robot, {});
  ASSERT_TRUE(dut.ok()) << dut.status();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  ASSERT_TRUE(dut->Update(none, none).ok());
  const Eigen::VectorXd start = Deg(-60, -60), goal = Deg(60, 60);
  // The robot 0.4 of a cell past its cell's centre towards the goal.
  const auto [si, sj] = CellOf(robot, start);
  Eigen::VectorXd now(2);
  for (int a = 0; a < 2; ++a) {
    const auto& ax = robot.axes()[static_cast<size_t>(a)];
    now[a] = ax.Center(a == 0 ? si : sj) + 0.4 * ax.step;
  }
  const ReplanResult r = dut->Replan(now, goal);
  ASSERT_EQ(r.status, planning::PlanStatus::kSuccess) << r.reason;
  ASSERT_GE(r.trajectory.waypoints.size(), 2u);
  const Eigen::VectorXd step = r.trajectory.waypoints[1].q - now;
  EXPECT_GT(step.dot(goal - now), 0.0) << "the first move heads for the goal";
}

// A goal in a pocket thinner than delta (D <= delta all round it, so the skeleton's ascent from
// it ends off the skeleton): the skeleton planner gives kGoalUnreachable, the fallback A* over
// cells with D > fallback_delta reaches it (slowly, near the walls); with the fallback off the
// robot stays.
TEST(Replanner, AGoalInAThinPocketIsReachedByTheFallback) {
  const auto robot = Scara();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  const auto dims = robot.CSpaceDims();
  // A 3 x 3 pocket around the goal's cell (D = 2 at its centre: a strict local maximum) walled
  // in, reached through a neck one cell wide (D = 1).
  const Eigen::VectorXd start = Deg(-60, -60), goal = Deg(60, 60);
  const auto [gi, gj] = CellOf(robot, goal);
  std::vector<uint8_t> occ(static_cast<size_t>(robot.CSpaceCells()), 0);
  for (int i = 0; i < dims[0]; ++i) {
    for (int j = 0; j < dims[1]; ++j) {
      const bool pocket = std::abs(i - gi) <= 1 && std::abs(j - gj) <= 1;
      const bool neck = i >= gi - 8 && i < gi - 1 && j == gj;
      const bool box = i >= gi - 8 && i <= gi + 3 && std::abs(j - gj) <= 3;
      if (box && !pocket && !neck) occ[static_cast<size_t>(i * dims[1] + j)] = 1;
    }
  }
  auto strict = Replanner::Create(robot, {.fallback_delta = 0});
  ASSERT_TRUE(strict.ok());
  ASSERT_TRUE(strict->Update(occ, none).ok());
  const ReplanResult refused = strict->Replan(start, goal);
  ASSERT_EQ(refused.status, planning::PlanStatus::kGoalUnreachable) << refused.reason;
  EXPECT_EQ(refused.trajectory.waypoints.size(), 1u);
  auto dut = Replanner::Create(robot, {});
  ASSERT_TRUE(dut.ok());
  ASSERT_TRUE(dut->Update(occ, none).ok());
  const ReplanResult r = dut->Replan(start, goal);
  ASSERT_EQ(r.status, planning::PlanStatus::kSuccess) << r.reason;
  EXPECT_NE(r.reason.find("by A*"), std::string::npos) << r.reason;
  EXPECT_LT((r.trajectory.waypoints.back().q - goal).norm(), 1e-9);
  for (double c : r.clearance) EXPECT_GT(c, 0.0);
}

// maps_ms and total_ms come from the injected clock: time that does not move measures zero,
// time moved by hand measures exactly that.
TEST(Replanner, TimesOnTheInjectedClock) {
  const auto robot = Scara();
  util::SimulatedClock clock;
  auto dut = Replanner::Create(robot, {}, clock);
  ASSERT_TRUE(dut.ok()) << dut.status();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  ASSERT_TRUE(dut->Update(none, none).ok());
  const Eigen::VectorXd start = Deg(-60, -60), goal = Deg(60, 60);
  const ReplanResult r = dut->Replan(start, goal);
  ASSERT_EQ(r.status, planning::PlanStatus::kSuccess) << r.reason;
  EXPECT_EQ(r.maps_ms, 0.0);
  EXPECT_EQ(r.total_ms, 0.0);
  clock.AdvanceNs(1'000'000);  // between calls: counted by neither
  const ReplanResult again = dut->Replan(start, goal);
  EXPECT_EQ(again.maps_ms, 0.0);
  EXPECT_EQ(again.total_ms, 0.0);
}

// A stop condition already true (a newer C-space update is waiting): kStopped at once, the
// robot stays, and the previous path is kept, so the next replan still fuses with it.
TEST(Replanner, AStoppedReplanStaysAndKeepsThePreviousPath) {
  const auto robot = Scara();
  auto dut = Replanner::Create(robot, {});
  ASSERT_TRUE(dut.ok()) << dut.status();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  ASSERT_TRUE(dut->Update(Disc(robot, 70, 75, 12), none).ok());
  Eigen::VectorXd start(2), goal(2);
  start << -60 * kDeg, -60 * kDeg;
  goal << 60 * kDeg, 60 * kDeg;
  const ReplanResult first = dut->Replan(start, goal);
  ASSERT_EQ(first.status, planning::PlanStatus::kSuccess) << first.reason;
  const Eigen::VectorXd now = first.trajectory.waypoints[2].q;
  const ReplanResult stopped = dut->Replan(now, goal, planning::StopCondition([] { return true; }));
  EXPECT_EQ(stopped.status, planning::PlanStatus::kStopped) << stopped.reason;
  ASSERT_EQ(stopped.trajectory.waypoints.size(), 1U);
  EXPECT_LT((stopped.trajectory.waypoints[0].q - now).norm(), 1e-12);
  const ReplanResult next = dut->Replan(now, goal);
  ASSERT_EQ(next.status, planning::PlanStatus::kSuccess) << next.reason;
  EXPECT_TRUE(next.fused);
}

// Pulled taut only where that costs no speed, on the final trajectory: over seeded random discs,
// the taut replanner's trajectory never takes longer than the raw skeleton one's (+1 ms).
TEST(Replanner, TautIsNeverSlowerThanRaw) {
  const auto robot = Scara();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> pos(30, 110), radius(5, 15);
  Eigen::VectorXd start(2), goal(2);
  start << -60 * kDeg, -60 * kDeg;
  goal << 60 * kDeg, 60 * kDeg;
  int compared = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const auto obstacle = Disc(robot, pos(rng), pos(rng), radius(rng));
    ReplanOptions raw_options;
    raw_options.taut = false;
    auto taut = Replanner::Create(robot, {});
    auto raw = Replanner::Create(robot, raw_options);
    ASSERT_TRUE(taut.ok() && raw.ok());
    ASSERT_TRUE(taut->Update(obstacle, none).ok() && raw->Update(obstacle, none).ok());
    const ReplanResult a = taut->Replan(start, goal), b = raw->Replan(start, goal);
    ASSERT_EQ(a.status, b.status) << "trial " << trial;
    if (a.status != planning::PlanStatus::kSuccess) continue;
    ++compared;
    EXPECT_LE(a.trajectory.waypoints.back().t, b.trajectory.waypoints.back().t + 1e-3)
        << "trial " << trial;
  }
  EXPECT_GE(compared, 6);
}

// A start whose C-cell is a C-obstacle (the C-space is conservative by a C-cell and an inflated
// workspace cell: the arm's own shadow blocks the cells next to it) but whose exact configuration
// is clear: with an exact checker it is joined to the free C-space by an exact-checked segment,
// driven slower than the open C-space allows, and the plan reaches the goal; without one, or when
// the exact check says the robot touches something, it is refused and the robot stays.
TEST(Replanner, AStartInACObstacleThatIsExactlyClearIsConnected) {
  const auto robot = Scara();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  const Eigen::VectorXd start = Deg(-60, -60), goal = Deg(60, 60);
  const auto [si, sj] = CellOf(robot, start);
  const auto around_start = Disc(robot, si, sj, 2);
  auto dut = Replanner::Create(robot, {});
  ASSERT_TRUE(dut.ok()) << dut.status();
  ASSERT_TRUE(dut->Update(around_start, none).ok());
  const ReplanResult grid_only = dut->Replan(start, goal);
  EXPECT_EQ(grid_only.status, planning::PlanStatus::kStartInCollision) << grid_only.reason;
  EXPECT_EQ(grid_only.trajectory.waypoints.size(), 1u);

  planning::ExactChecker clear(robot);  // nothing near the robot
  const ReplanResult r = dut->Replan(start, goal, {}, &clear);
  ASSERT_EQ(r.status, planning::PlanStatus::kSuccess) << r.reason;
  EXPECT_TRUE(r.start_connected);
  EXPECT_FALSE(r.goal_connected);
  EXPECT_FALSE(r.fused);
  EXPECT_NE(r.reason.find("exact-checked"), std::string::npos) << r.reason;
  const auto& w = r.trajectory.waypoints;
  ASSERT_GE(w.size(), 3u);
  EXPECT_LT((w.front().q - start).norm(), 1e-9);
  EXPECT_LT((w.back().q - goal).norm(), 1e-9);
  EXPECT_FALSE(r.trajectory.stopped_early);
  // In the blocked cells the robot moves, at most at the connection's speed: lambda sqrt(floor)
  // with floor = max(d_secu, (0.25 * 1 / 0.5)^2) = 1 C-cell, 0.5 rad/s.
  bool moved_in_blocked = false;
  for (const auto& p : w) {
    const auto [i, j] = CellOf(robot, p.q);
    if (around_start[static_cast<size_t>(i * robot.CSpaceDims()[1] + j)] == 0) continue;
    EXPECT_LE(p.qdot.cwiseAbs().maxCoeff(), 0.5 + 1e-6);
    moved_in_blocked |= p.qdot.cwiseAbs().maxCoeff() > 1e-3;
  }
  EXPECT_TRUE(moved_in_blocked);

  // Something touching the first link at the start: still refused, the exact reason given.
  planning::ExactChecker touching(robot);
  const auto X = robot.Forward(robot.FullConfig({start.data(), 2}));
  touching.SetStatic({robot::Shape::Sphere(X[1].translation(), 0.05)});
  ASSERT_LT(touching.Clearance(start), 0.02);
  const ReplanResult refused = dut->Replan(start, goal, {}, &touching);
  EXPECT_EQ(refused.status, planning::PlanStatus::kStartInCollision) << refused.reason;
  EXPECT_NE(refused.reason.find("exact"), std::string::npos) << refused.reason;
  EXPECT_EQ(refused.trajectory.waypoints.size(), 1u);
}

// The last stretch to a goal whose C-cell is a C-obstacle (the arm's own shadow): from a robot
// within direct_goal_cells, the plan is the straight exact-checked segment to the goal, not back
// through its cell's centre (at sensor rate that would hold the robot short of the goal).
TEST(Replanner, ANearGoalInACObstacleIsReachedStraightFromWhereTheRobotIs) {
  const auto robot = Scara();
  const std::vector<uint8_t> none(static_cast<size_t>(robot.CSpaceCells()), 0);
  const Eigen::VectorXd goal = Deg(60, 60);
  const auto [gi, gj] = CellOf(robot, goal);
  auto dut = Replanner::Create(robot, {});
  ASSERT_TRUE(dut.ok()) << dut.status();
  ASSERT_TRUE(dut->Update(Disc(robot, gi, gj, 0), none).ok());  // the goal's cell only
  // The robot in the next cell, off its centre.
  const auto& ax = robot.axes();
  Eigen::VectorXd now(2);
  now << ax[0].Center(gi - 1) + 0.3 * ax[0].step, ax[1].Center(gj) - 0.2 * ax[1].step;
  planning::ExactChecker clear(robot);
  const ReplanResult r = dut->Replan(now, goal, {}, &clear);
  ASSERT_EQ(r.status, planning::PlanStatus::kSuccess) << r.reason;
  EXPECT_TRUE(r.goal_connected);
  const auto& w = r.trajectory.waypoints;
  ASSERT_GE(w.size(), 2u);
  EXPECT_LT((w.back().q - goal).norm(), 1e-9);
  const Eigen::VectorXd d = (goal - now).normalized();
  for (const auto& p : w) {
    const Eigen::VectorXd off = (p.q - now) - d * d.dot(p.q - now);
    EXPECT_LT(off.norm(), 1e-9) << "on the straight segment";
  }
  EXPECT_FALSE(r.trajectory.stopped_early);
}

}  // namespace
}  // namespace ilot::replan
