// Exact checks and planning next to surfaces (issue 14): ExactChecker against an independent
// brute force (scene::WorkspaceClearance, cell by cell), the segment bound against dense
// sampling, and PlanNear on the SCARA's C-space: clear starts in C-obstacle cells are connected to
// a free cell, truly colliding ones are still refused.
#include "ilot/planning/near.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "ilot/maps/cspace_maps.h"
#include "ilot/planning/exact_check.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/robot/inverse_kinematics.h"
#include "ilot/scenario/scenario.h"
#include "ilot/scene/pipeline.h"
#include "ilot/scene/workspace_clearance.h"

namespace ilot::planning {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

robot::RobotModel Load(const std::string& path) {
  auto r = robot::RobotModel::Load(path);
  EXPECT_TRUE(r.ok()) << r.status();
  return *std::move(r);
}

/// Baxter without its frame-0 body (the S0 column, fixed to the base): ExactChecker leaves
/// frame-0 bodies out (nothing planning does changes their distances), so the brute-force
/// reference, which measures every body, gets the same robot without it.
robot::RobotModel BaxterWithoutColumn() {
  std::ifstream in("robots/baxter-right.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const auto at = text.find("  - name: upper_shoulder");
  const auto end = text.find("  - name: lower_shoulder");
  EXPECT_TRUE(at != std::string::npos && end != std::string::npos && at < end);
  text.erase(at, end - at);
  auto r = robot::RobotModel::Parse(text, "robots/baxter-right.yaml");
  EXPECT_TRUE(r.ok()) << r.status();
  return *std::move(r);
}

Eigen::VectorXd RandomQ(const robot::RobotModel& robot, std::mt19937& rng) {
  Eigen::VectorXd q(robot.planning_dofs());
  for (int a = 0; a < robot.planning_dofs(); ++a) {
    const robot::CSpaceAxis& ax = robot.axes()[static_cast<size_t>(a)];
    std::uniform_real_distribution<double> u(ax.limit_min, ax.limit_max);
    q[a] = u(rng);
  }
  return q;
}

std::vector<robot::Shape> Shapes(const scene::Scene& s) {
  std::vector<robot::Shape> out;
  for (const auto& o : s.objects) out.push_back(o.shape);
  return out;
}

/// The occupied cells of `labels` as one box object each: the brute-force twin of SetCells.
scene::Scene CellScene(const grid::WorkspaceGrid& g, const std::vector<uint8_t>& labels) {
  scene::Scene s;
  for (int64_t c = 0; c < g.Cells(); ++c) {
    if (labels[static_cast<size_t>(c)] == 1 || labels[static_cast<size_t>(c)] == 2) {
      s.objects.push_back(
          {.name = "cell",
           .shape = robot::Shape::Box(g.Center(c), Eigen::Vector3d::Constant(0.5 * g.cell_m)),
           .human = false});
    }
  }
  return s;
}

TEST(ExactChecker, ClearanceMatchesBruteForceOnShapesAndCells) {
  const robot::RobotModel robot = BaxterWithoutColumn();
  const grid::WorkspaceGrid g{Eigen::Vector3d(0.3, -0.6, -0.5), 0.05, {14, 24, 8}};
  std::mt19937 rng(7);
  std::vector<uint8_t> labels(static_cast<size_t>(g.Cells()), 0);
  std::bernoulli_distribution occ(0.08);
  for (auto& l : labels) l = occ(rng) ? 1 : 0;
  labels[5] = 2;  // a human cell counts too
  scene::Scene statics;
  statics.objects.push_back(
      {.name = "post",
       .shape = robot::Shape::Cylinder({0.4, 0.5, -0.4}, {0.4, 0.5, 0.2}, 0.04),
       .human = false});
  ExactChecker dut(robot);
  ASSERT_TRUE(dut.SetCells(g, labels).ok());
  dut.SetStatic(Shapes(statics));
  EXPECT_LT(dut.obstacle_count(), static_cast<size_t>(std::count_if(labels.begin(), labels.end(),
                                                                    [](uint8_t l) { return l; })) +
                                      1);  // runs merged
  scene::Scene all = CellScene(g, labels);
  all.objects.push_back(statics.objects[0]);
  const scene::WorkspaceClearance ref(robot, all);
  int contacts = 0, clear = 0;
  for (int i = 0; i < 60; ++i) {
    const Eigen::VectorXd q = RandomQ(robot, rng);
    // Exact up to kSearchCapM (beyond, the checker reports the cap: a lower bound).
    const double a = dut.Clearance(q), b = std::min(ref.MinDistance(q), kSearchCapM);
    EXPECT_NEAR(a, b, 1e-6) << "sample " << i;
    (a == 0 ? contacts : clear)++;
  }
  EXPECT_GT(contacts, 0);
  EXPECT_GT(clear, 0);
  // Wrong label count: an error, not a crash.
  EXPECT_FALSE(dut.SetCells(g, std::vector<uint8_t>(3, 1)).ok());
}

TEST(ExactChecker, SegmentBoundIsConservative) {
  const robot::RobotModel robot = BaxterWithoutColumn();
  scene::Scene s;
  s.objects.push_back({.name = "table",
                       .shape = robot::Shape::Box({0.75, -0.2, -0.42}, {0.25, 0.45, 0.02}),
                       .human = false});
  s.objects.push_back({.name = "bin",
                       .shape = robot::Shape::Box({0.7, -0.35, -0.3}, {0.1, 0.08, 0.1}),
                       .human = false});
  ExactChecker dut(robot, {.sample_m = 0.01});
  dut.SetStatic(Shapes(s));
  const scene::WorkspaceClearance ref(robot, s);
  std::mt19937 rng(3);
  std::normal_distribution<double> step(0.0, 0.25);
  int checked = 0;
  for (int i = 0; i < 40; ++i) {
    const Eigen::VectorXd a = RandomQ(robot, rng);
    Eigen::VectorXd b = a;
    for (int k = 0; k < b.size(); ++k) b[k] += step(rng);
    const SegmentCheck c = dut.CheckJointSegment(a, b, 0.0);
    if (!c.ok) continue;
    ++checked;
    double dense = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= 2000; ++k) {
      const double t = k / 2000.0;
      dense = std::min(dense, ref.MinDistance(a + t * (b - a)));
    }
    EXPECT_LE(c.min_clearance_m, dense + 1e-9) << "segment " << i;
    EXPECT_GE(c.min_clearance_m, dense - dut.options().sample_m) << "bound too loose " << i;
    // The motion bound really bounds how far a body moves: control by the frame origins.
    const auto fa = robot.Forward(robot.FullConfig({a.data(), static_cast<size_t>(a.size())}));
    const auto fb = robot.Forward(robot.FullConfig({b.data(), static_cast<size_t>(b.size())}));
    for (size_t f = 0; f < fa.size(); ++f)
      EXPECT_LE((fa[f].translation() - fb[f].translation()).norm(), dut.MotionBound(a, b) + 1e-9);
  }
  EXPECT_GT(checked, 5);
}

TEST(ExactChecker, CartesianSegmentFollowsTheLine) {
  const robot::RobotModel robot = Load("robots/baxter-right.yaml");
  ExactChecker dut(robot);
  const Eigen::VectorXd q = Eigen::Vector4d(-20, 10, 0, 70) * kDeg;
  const SegmentCheck c = dut.CheckCartesianSegment(q, {0, 0, -0.10}, 0.01);
  ASSERT_TRUE(c.ok) << c.detail;
  ASSERT_GE(c.joints.size(), 10u);
  const Eigen::Vector3d p0 =
      robot::ToolPoint(robot, std::vector<double>(q.data(), q.data() + q.size()));
  for (const Eigen::VectorXd& j : c.joints) {
    const Eigen::Vector3d p =
        robot::ToolPoint(robot, std::vector<double>(j.data(), j.data() + j.size()));
    EXPECT_NEAR((p - p0).head<2>().norm(), 0.0, 1e-3);  // straight down
  }
  const Eigen::VectorXd& last = c.joints.back();
  EXPECT_NEAR(
      robot::ToolPoint(robot, std::vector<double>(last.data(), last.data() + last.size())).z(),
      p0.z() - 0.10, 1e-3);
  // Bad input is a reason, not a crash.
  EXPECT_FALSE(dut.CheckCartesianSegment(q, {std::nan(""), 0, 0}, 0.01).ok);
}

/// The SCARA on a cluttered table, maps and semantic grid from the offline pipeline.
class NearScara : public ::testing::Test {
 protected:
  void SetUp() override {
    robot_ = std::make_unique<robot::RobotModel>(Load("robots/abb-irb910sc-2d.yaml"));
    auto p = scene::OfflinePipeline::Create(*robot_, std::nullopt, "");
    ASSERT_TRUE(p.ok()) << p.status();
    pipe_ = std::make_unique<scene::OfflinePipeline>(*std::move(p));
    scene::ClutterOptions o;
    o.objects = 10;
    o.tall_share = 0.0;
    scene_ = scene::RandomClutter(1004, o);
    // A ball at link height beyond link 1's reach: link 2 and the quill meet it, the C-space
    // stays connected.
    scene_.objects.push_back(
        {.name = "ball", .shape = robot::Shape::Sphere({0.45, 0.05, 0.05}, 0.04), .human = false});
    ASSERT_TRUE(pipe_->SetScene(scene_, 1.5).ok());
    exact_ = std::make_unique<ExactChecker>(*robot_);
    ASSERT_TRUE(exact_->SetCells(pipe_->grid(), pipe_->labels()).ok());
    exact_->SetStatic(Shapes(scene_));
  }
  std::unique_ptr<robot::RobotModel> robot_;
  std::unique_ptr<scene::OfflinePipeline> pipe_;
  scene::Scene scene_;
  std::unique_ptr<ExactChecker> exact_;
};

TEST_F(NearScara, ClearStartInObstacleCellIsConnectedToAFreeCell) {
  const CSpaceGrid& g = pipe_->maps().grid;
  std::mt19937 rng(11);
  // The goal: the cell farthest from every obstacle (in the largest free region).
  const int64_t far = std::max_element(g.distance.begin(), g.distance.end()) - g.distance.begin();
  const Eigen::VectorXd goal = g.JointsOfCell(far);
  ASSERT_GT(g.distance[static_cast<size_t>(g.CellAtJoints(goal))], 2.0F);
  int connected = 0, refused_clear = 0, candidates = 0;
  SkeletonAStar planner({.skeleton = {.delta = 2.0}});
  for (int i = 0; i < 4000 && connected < 5; ++i) {
    const Eigen::VectorXd q = RandomQ(*robot_, rng);
    const int64_t cell = g.CellAtJoints(q);
    if (g.occupancy[static_cast<size_t>(cell)] == 0 && g.distance[static_cast<size_t>(cell)] > 0)
      continue;
    const double c = exact_->Clearance(q);
    if (c < 0.025 || c > 0.05) continue;
    ++candidates;
    // The plain planner refuses it...
    std::string detail;
    ASSERT_EQ(CheckRequest(g, {.start = cell, .goal = g.CellAtJoints(goal)}, &detail),
              PlanStatus::kStartInCollision);
    // ... the near planner connects it.
    const NearPlan p = PlanNear(planner, g, *exact_, q, goal);
    if (p.status == PlanStatus::kStartInCollision) {
      // Allowed only when no straight connection keeps the connecting margin.
      ++refused_clear;
      EXPECT_NE(p.detail.find("no free C-cell"), std::string::npos) << p.detail;
      continue;
    }
    if (p.status != PlanStatus::kSuccess) continue;  // no path on the skeleton at this delta
    ++connected;
    ASSERT_TRUE(p.start_connected);
    ASSERT_GE(p.segments.size(), 2u);
    const NearSegment& s = p.segments.front();
    EXPECT_EQ(s.kind, SegmentKind::kConnectStart);
    EXPECT_TRUE(s.joints.front().isApprox(q));
    const int64_t end = g.CellAtJoints(s.joints.back());
    EXPECT_EQ(g.occupancy[static_cast<size_t>(end)], 0);
    EXPECT_GT(g.distance[static_cast<size_t>(end)], 0.0F);
    EXPECT_GE(s.min_clearance_m, NearOptions{}.connect_margin_m);
    EXPECT_LT(s.speed_scale, 1.0);
    // Independently: the connection is clear by the margin minus the sampling bound.
    const scene::WorkspaceClearance ref(*robot_, CellScene(pipe_->grid(), pipe_->labels()));
    for (int k = 0; k <= 200; ++k) {
      const Eigen::VectorXd x =
          s.joints.front() + (k / 200.0) * (s.joints.back() - s.joints.front());
      EXPECT_GE(ref.MinDistance(x), NearOptions{}.connect_margin_m - 1e-9);
    }
    // The grid segment starts where the connection ends.
    EXPECT_TRUE(p.segments[1].joints.front().isApprox(g.JointsOfCell(end), 1e-9));
  }
  EXPECT_GE(connected, 3) << candidates << " candidates";
  EXPECT_LE(refused_clear, connected) << "clear starts refused";
}

TEST_F(NearScara, CollidingStartIsStillRefused) {
  const CSpaceGrid& g = pipe_->maps().grid;
  std::mt19937 rng(5);
  const Eigen::VectorXd goal = g.JointsOfCell(
      maps::NearestClearCell(g, g.CellAtJoints(Eigen::Vector2d(-110, 70) * kDeg), 3.0));
  SkeletonAStar planner({.skeleton = {.delta = 2.0}});
  int refused = 0;
  for (int i = 0; i < 4000 && refused < 3; ++i) {
    const Eigen::VectorXd q = RandomQ(*robot_, rng);
    const double c = exact_->Clearance(q);
    if (c >= 0.01) continue;
    const NearPlan p = PlanNear(planner, g, *exact_, q, goal);
    EXPECT_EQ(p.status, PlanStatus::kStartInCollision) << p.detail;
    EXPECT_NE(p.detail.find("exact start configuration is clear by"), std::string::npos)
        << p.detail;
    EXPECT_TRUE(p.segments.empty());
    ++refused;
    // The same configuration as a goal.
    const NearPlan r = PlanNear(planner, g, *exact_, goal, q);
    EXPECT_EQ(r.status, PlanStatus::kGoalInCollision) << r.detail;
  }
  EXPECT_EQ(refused, 3);
}

TEST(PlanApproach, StraightDownAndBackWithChecks) {
  const robot::RobotModel robot = Load("robots/baxter-right.yaml");
  ExactChecker exact(robot);
  const Eigen::VectorXd station = Eigen::Vector4d(-20, 10, 0, 70) * kDeg;
  const ApproachPlan a =
      PlanApproach(exact, exact, station, {.direction_0 = {0, 0, -2}, .distance_m = 0.1});
  ASSERT_TRUE(a.ok) << a.detail;
  EXPECT_TRUE(a.approach.joints.back().isApprox(station, 1e-9));
  EXPECT_TRUE(a.approach.joints.front().isApprox(a.pre_grasp, 1e-9));
  EXPECT_TRUE(a.retreat.joints.front().isApprox(station, 1e-9));
  const auto tp = [&](const Eigen::VectorXd& q) {
    return robot::ToolPoint(robot, std::vector<double>(q.data(), q.data() + q.size()));
  };
  EXPECT_NEAR(tp(a.pre_grasp).z() - tp(station).z(), 0.1, 1e-3);
  // Invalid declarations are reasons.
  EXPECT_FALSE(
      PlanApproach(exact, exact, station, {.direction_0 = {0, 0, 0}, .distance_m = 0.1}).ok);
  EXPECT_FALSE(
      PlanApproach(exact, exact, station, {.direction_0 = {0, 0, -1}, .distance_m = -0.1}).ok);
  EXPECT_FALSE(
      PlanApproach(exact, exact, station, {.direction_0 = {0, 0, -1}, .distance_m = std::nan("")})
          .ok);
  // A surface under the line: the approach that would go through it fails with the reason.
  ExactChecker blocked(robot);
  blocked.SetStatic(std::vector<robot::Shape>{robot::Shape::Box(
      tp(station) + Eigen::Vector3d(0, 0, 0.05), Eigen::Vector3d(0.1, 0.1, 0.005))});
  const ApproachPlan b = PlanApproach(blocked, blocked, station, {});
  EXPECT_FALSE(b.ok);
  EXPECT_NE(b.detail.find("approach"), std::string::npos) << b.detail;
}

/// A shipped scenario's cell as the planning side sees it: the static solids away from the
/// robot's base (those within 20 cm of it, pedestal and torso, are the robot's own mount) voxelised
/// into the robot's grid (the semantic grid perception would give) and projected, plus the exact
/// checker on the same solids and cells.
struct Cell {
  scenario::Scenario sc;
  std::unique_ptr<scene::OfflinePipeline> pipe;
  std::vector<robot::Shape> statics;
};
Cell LoadCell(const std::string& file, std::vector<robot::Shape> extra = {}) {
  auto sc = scenario::Scenario::Load(file);
  EXPECT_TRUE(sc.ok()) << sc.status();
  Cell c{.sc = *std::move(sc), .pipe = nullptr, .statics = {}};
  scene::Scene s;
  for (const robot::Shape& shape : c.sc.StaticShapes0()) {
    if (robot::DistanceToPoint(shape, Eigen::Vector3d::Zero()) < 0.2) continue;  // the mount
    c.statics.push_back(shape);
  }
  for (const robot::Shape& shape : extra) c.statics.push_back(shape);
  for (const robot::Shape& shape : c.statics) s.objects.push_back({"solid", shape, false});
  auto p = scene::OfflinePipeline::Create(c.sc.robot, std::nullopt, "");
  EXPECT_TRUE(p.ok()) << p.status();
  c.pipe = std::make_unique<scene::OfflinePipeline>(*std::move(p));
  EXPECT_TRUE(c.pipe->SetScene(s, 1.5).ok());
  return c;
}

Eigen::VectorXd Planning(const robot::RobotModel& robot, const std::vector<double>& q) {
  Eigen::VectorXd out(robot.planning_dofs());
  for (int a = 0; a < out.size(); ++a) out[a] = q[static_cast<size_t>(a)];
  return out;
}

/// Plans `start` (planning joints) -> `to` station with its approach; checks every segment and
/// returns the end of the retreat (the pre-grasp), where the next move starts.
Eigen::VectorXd ExpectStationPlan(const Cell& c, const Eigen::VectorXd& start,
                                  const std::string& to, double max_station_clearance_m) {
  const scenario::Station& b = c.sc.stations[static_cast<size_t>(c.sc.FindStation(to))];
  EXPECT_TRUE(b.approach.has_value()) << to;
  if (!b.approach) return start;
  ExactChecker exact(c.sc.robot);
  EXPECT_TRUE(exact.SetWrist(b.q).ok());
  exact.SetStatic(c.statics);
  EXPECT_TRUE(exact.SetCells(c.pipe->grid(), c.pipe->labels(), /*skip_explained=*/true).ok());
  const Eigen::VectorXd station = Planning(c.sc.robot, b.q);
  const double at_station = exact.Clearance(station);
  EXPECT_GT(at_station, 0.005) << to;
  EXPECT_LT(at_station, max_station_clearance_m) << to << ": a pick next to the surface";
  SkeletonAStar planner({.skeleton = {.delta = 2.0}});
  const StationPlan p = PlanToStation(planner, c.pipe->maps().grid, exact, exact, start, station,
                                      Approach{.direction_0 = *b.ApproachDirection0(c.sc.robot),
                                               .distance_m = b.approach->distance_m});
  EXPECT_EQ(p.plan.status, PlanStatus::kSuccess) << "-> " << to << ": " << p.plan.detail;
  EXPECT_TRUE(p.approach.ok) << p.approach.detail;
  if (p.plan.status != PlanStatus::kSuccess || p.plan.segments.size() < 2) return start;
  const NearSegment& last = p.plan.segments.back();
  EXPECT_EQ(last.kind, SegmentKind::kApproach);
  EXPECT_TRUE(last.joints.back().isApprox(station, 1e-9));
  EXPECT_GE(last.min_clearance_m, NearOptions{}.approach_margin_m);
  EXPECT_GE(p.approach.retreat.min_clearance_m, NearOptions{}.approach_margin_m);
  // Every waypoint of the whole plan, and the retreat, is clear of the solids.
  for (const Eigen::VectorXd& q : p.plan.Joints()) EXPECT_GT(exact.Clearance(q), 0.0);
  EXPECT_TRUE(p.approach.retreat.joints.front().isApprox(station, 1e-9));
  return p.approach.retreat.joints.back();
}

TEST(NearScenario, CookingIslandPickOneCmAboveTheTableAndPlaceIntoABin) {
  // A bin on the former output table around the place station's tool point: four walls.
  auto sc = scenario::Scenario::Load("scenarios/cooking-island.yaml");
  ASSERT_TRUE(sc.ok()) << sc.status();
  const scenario::Station& place = sc->stations[static_cast<size_t>(sc->FindStation("out_place"))];
  // The flange at the place station, in the base frame, and the table top under it.
  const Eigen::Vector3d fp =
      sc->X_W0().inverse() * sc->X_W_R * sc->robot.Flange(place.q).translation();
  const auto statics0 = sc->StaticShapes0();
  const robot::Shape& table = statics0[static_cast<size_t>(
      std::find_if(sc->background.begin(), sc->background.end(),
                   [](const scenario::Solid& x) { return x.name == "former_out_table"; }) -
      sc->background.begin())];
  const double table_top = table.a.z() + table.half.z();
  std::vector<robot::Shape> bin;
  const double r = 0.15, h = 0.03;  // a 30 x 30 x 6 cm bin
  for (int side = 0; side < 4; ++side) {
    const Eigen::Vector3d d = side < 2 ? Eigen::Vector3d(side == 0 ? r : -r, 0, 0)
                                       : Eigen::Vector3d(0, side == 2 ? r : -r, 0);
    const Eigen::Vector3d half =
        side < 2 ? Eigen::Vector3d(0.005, r, h) : Eigen::Vector3d(r, 0.005, h);
    bin.push_back(robot::Shape::Box(Eigen::Vector3d(fp.x(), fp.y(), table_top + h) + d, half));
  }
  const Cell c = LoadCell("scenarios/cooking-island.yaml", bin);
  const auto q = [&](const char* name) {
    return Planning(c.sc.robot, c.sc.stations[static_cast<size_t>(c.sc.FindStation(name))].q);
  };
  // Pick 1 cm above the table, retreat, place into the bin (the part's bottom inside it).
  const Eigen::VectorXd after_pick = ExpectStationPlan(c, q("above_out"), "out_pick", 0.015);
  ExpectStationPlan(c, after_pick, "out_place", 0.05);
}

TEST(NearScenario, BaxterTableBinsWithStraightApproach) {
  const Cell c = LoadCell("scenarios/baxter-table.yaml");
  const auto q = [&](const char* name) {
    return Planning(c.sc.robot, c.sc.stations[static_cast<size_t>(c.sc.FindStation(name))].q);
  };
  const Eigen::VectorXd after = ExpectStationPlan(c, q("left_bin"), "right_bin", 10.0);
  ExpectStationPlan(c, after, "left_bin", 10.0);
}

}  // namespace
}  // namespace ilot::planning
