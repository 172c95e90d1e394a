// Scene files, voxelisation, workspace clearance (FCL against analytic point distances) and the
// offline pipeline on the SCARA (LUT file == on-demand projector, every planner, failure reasons).
#include "ilot/scene/scene.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "ilot/lut/lut_file.h"
#include "ilot/scene/pipeline.h"
#include "ilot/scene/render.h"
#include "ilot/scene/workspace_clearance.h"

namespace ilot::scene {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180.0;

std::string Dir() {
  static const std::string d = [] {
    auto p = fs::temp_directory_path() / ("ilot_scene_test_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p.string();
  }();
  return d;
}

robot::RobotModel Scara() {
  auto m = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  EXPECT_TRUE(m.ok()) << m.status();
  return *std::move(m);
}

Eigen::VectorXd Deg(double a, double b) { return Eigen::Vector2d(a * kDeg, b * kDeg); }

// Fuzzing (tests/fuzz/scene_yaml_fuzz) found that ToYaml wrote names unquoted into flow maps:
// an object without a name (default "objects[1]") or a name with a comma, quote, brace or
// control byte gave YAML that did not parse back.
TEST(Scene, ToYamlQuotesNamesSoAnyNameRoundTrips) {
  const std::string text =
      "name: \"cell, {a} \\\"b\\\" \\x1d\"\n"
      "objects:\n"
      "  - {name: tray, type: sphere, center: [0, 0, 0], radius: 0.1}\n"
      "  - {type: sphere, center: [0.2, 0, 0], radius: 0.1}\n"
      "  - {name: \"a]b,c: d\\t\\x7f#\", type: sphere, center: [0.4, 0, 0], radius: 0.1}\n";
  auto s = Scene::Parse(text, "names.yaml");
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->objects.size(), 3u);
  EXPECT_EQ(s->objects[1].name, "objects[1]");
  auto again = Scene::Parse(s->ToYaml(), "round-trip");
  ASSERT_TRUE(again.ok()) << again.status() << "\n" << s->ToYaml();
  EXPECT_EQ(again->name, s->name);
  EXPECT_EQ(again->name, "cell, {a} \"b\" \x1d");
  ASSERT_EQ(again->objects.size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(again->objects[i].name, s->objects[i].name);
  EXPECT_EQ(again->objects[2].name, "a]b,c: d\t\x7f#");
  EXPECT_EQ(again->ToYaml(), s->ToYaml());
}

TEST(Scene, ParsesShippedScenesAndRoundTrips) {
  for (const char* f :
       {"scenes/scara-clutter.yaml", "scenes/scara-empty.yaml", "scenes/baxter-table.yaml"}) {
    auto s = Scene::Load(f);
    ASSERT_TRUE(s.ok()) << s.status();
    auto again = Scene::Parse(s->ToYaml(), "round-trip");
    ASSERT_TRUE(again.ok()) << again.status() << "\n" << s->ToYaml();
    ASSERT_EQ(again->objects.size(), s->objects.size());
    for (size_t i = 0; i < s->objects.size(); ++i) {
      const auto &a = s->objects[i].shape, &b = again->objects[i].shape;
      EXPECT_EQ(a.type, b.type);
      EXPECT_LT((a.a - b.a).norm(), 1e-5);
      EXPECT_LT((a.b - b.b).norm(), 1e-5);
      EXPECT_LT((a.half - b.half).norm(), 1e-5);
      EXPECT_LT((a.rotation - b.rotation).norm(), 1e-5);
      EXPECT_EQ(s->objects[i].human, again->objects[i].human);
    }
  }
  auto baxter = Scene::Load("scenes/baxter-table.yaml");
  ASSERT_TRUE(baxter.ok());
  int humans = 0;
  for (const auto& o : baxter->objects) humans += o.human ? 1 : 0;
  EXPECT_EQ(humans, 3);
}

TEST(Scene, ErrorsNameTheFieldAndLine) {
  auto bad = Scene::Parse("objects:\n  - {type: cone, center: [0, 0, 0]}\n", "x.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("x.yaml:2:"), std::string::npos) << bad.status();
  EXPECT_NE(bad.status().message().find("unknown shape 'cone'"), std::string::npos);
  auto neg =
      Scene::Parse("objects:\n  - {type: sphere, center: [0, 0, 0], radius: -1}\n", "y.yaml");
  ASSERT_FALSE(neg.ok());
  EXPECT_NE(neg.status().message().find("objects[0].radius"), std::string::npos) << neg.status();
  EXPECT_FALSE(Scene::Parse("name: a\n", "z.yaml").ok());
  EXPECT_FALSE(Scene::Parse("objects: []\nframe: world\n", "w.yaml").ok());
  // Unknown keys and wrong types are errors naming file:line:column, not exceptions.
  auto typo =
      Scene::Parse("objects:\n  - {type: sphere, centre: [0, 0, 0], radius: 1}\n", "t.yaml");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.status().message().find("t.yaml:2:20: objects[0].centre: unknown field"),
            std::string::npos)
      << typo.status();
  auto listed = Scene::Parse("name: [a]\nobjects: []\n", "l.yaml");
  ASSERT_FALSE(listed.ok());
  EXPECT_NE(listed.status().message().find("l.yaml:1:7: scene.name: expected a string"),
            std::string::npos)
      << listed.status();
  auto human = Scene::Parse(
      "objects:\n  - {type: sphere, center: [0, 0, 0], radius: 1, human: [yes]}\n", "h.yaml");
  ASSERT_FALSE(human.ok());
  EXPECT_NE(human.status().message().find("h.yaml:2:57: objects[0].human: expected true or false"),
            std::string::npos)
      << human.status();
  EXPECT_FALSE(Scene::Load("/nonexistent/scene.yaml").ok());
}

// A box of half 1e308 m aborted FCL (doSimplex2) in `ilotctl plan`: sizes and positions beyond
// the documented limits (robots/README.md "Limits", the same shapes) are refused at load.
TEST(Scene, PhysicalRangesAreCheckedAtLoad) {
  auto huge = Scene::Parse(
      "objects:\n  - {type: box, center: [0.5, 0, 0.2], half: [1e308, 1e308, 1e308]}\n", "b.yaml");
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.status().message().find("b.yaml:2:"), std::string::npos) << huge.status();
  EXPECT_NE(huge.status().message().find("objects[0].half[0]: 1e+308 m is outside"),
            std::string::npos)
      << huge.status();
  auto far =
      Scene::Parse("objects:\n  - {type: sphere, center: [1e300, 0, 0], radius: 0.1}\n", "f.yaml");
  ASSERT_FALSE(far.ok());
  EXPECT_NE(far.status().message().find("objects[0].center[0]"), std::string::npos) << far.status();
  auto tilted = Scene::Parse(
      "objects:\n  - {type: box, center: [0, 0, 0], half: [1, 1, 1], rpy_deg: [0, 1e300, 0]}\n",
      "r.yaml");
  EXPECT_FALSE(tilted.ok());
  EXPECT_TRUE(
      Scene::Parse("objects:\n  - {type: box, center: [100, 0, 0], half: [100, 1, 1]}\n", "ok.yaml")
          .ok());
}

TEST(Scene, VoxelisationMatchesVolumeAndLabels) {
  const grid::WorkspaceGrid g{{-0.5, -0.5, -0.5}, 0.02, {50, 50, 50}};
  Scene s;
  s.objects.push_back({"ball", robot::Shape::Sphere({0.1, 0, 0}, 0.15), false});
  s.objects.push_back(
      {"hand", robot::Shape::Capsule({-0.3, -0.3, 0}, {-0.3, -0.3, 0.2}, 0.05), true});
  s.objects.push_back({"overlap", robot::Shape::Sphere({-0.3, -0.3, 0.1}, 0.08), false});
  const auto labels = Voxelize(s, g);
  int64_t obstacle = 0, human = 0;
  for (size_t c = 0; c < labels.size(); ++c) {
    obstacle += labels[c] == 1;
    human += labels[c] == 2;
    const Eigen::Vector3d p = g.Center(static_cast<int64_t>(c));
    // Inside a shape (by more than half a cell): occupied; farther than half a cell: free.
    const double d_ball = robot::DistanceToPoint(s.objects[0].shape, p);
    const double d_hand = robot::DistanceToPoint(s.objects[1].shape, p);
    const double d_over = robot::DistanceToPoint(s.objects[2].shape, p);
    if (d_hand <= 0.01) {
      ASSERT_EQ(labels[c], 2) << "human wins at " << p.transpose();
    } else if (d_ball <= 0.01 || d_over <= 0.01) {
      ASSERT_EQ(labels[c], 1) << p.transpose();
    } else {
      ASSERT_EQ(labels[c], 0) << p.transpose();
    }
  }
  // Ball of radius 0.15 + 0.01 margin: 4/3 pi 0.16^3 / 0.02^3 = 2145 cells (+- 10 %).
  EXPECT_NEAR(static_cast<double>(obstacle), 2145.0 + 0.0, 400.0);
  EXPECT_GT(human, 100);
  EXPECT_EQ(OccupiedCells(labels).size(), static_cast<size_t>(obstacle + human));
}

TEST(Scene, WorkspaceClearanceEqualsAnalyticSphereDistance) {
  const auto robot = Scara();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> xy(-0.7, 0.7), z(-0.4, 0.3), q1(-140, 140), q2(-150, 150);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d c(xy(rng), xy(rng), z(rng));
    const double r = 0.03;
    Scene s;
    s.objects.push_back({"s", robot::Shape::Sphere(c, r), false});
    const WorkspaceClearance dut(robot, s);
    const Eigen::VectorXd q = Deg(q1(rng), q2(rng));
    const std::vector<double> qp{q[0], q[1]};
    double want = std::numeric_limits<double>::infinity();
    for (const robot::Shape& sh : robot.WorldShapes(robot.FullConfig(qp))) {
      want = std::min(want, robot::DistanceToPoint(sh, c));
    }
    if (want <= r) continue;  // centre inside or touching: FCL's contact depth is not compared
    ++compared;
    ASSERT_NEAR(dut.MinDistance(q), want - r, 1e-4) << "trial " << trial;
  }
  EXPECT_GT(compared, 150);
  // Humans are not counted unless asked.
  Scene h;
  h.objects.push_back({"h", robot::Shape::Sphere({0.3, 0, 0}, 0.05), true});
  EXPECT_TRUE(std::isinf(WorkspaceClearance(robot, h).MinDistance(Deg(0, 0))));
  EXPECT_EQ(
      WorkspaceClearance(robot, h, {.obstacles = false, .humans = true}).MinDistance(Deg(0, 0)),
      0.0);
}

TEST(Scene, RandomClutterIsSeededAndKeepsPointsClear) {
  ClutterOptions o;
  o.keep_clear = {{0.3, 0.0}};
  o.keep_clear_m = 0.15;
  const Scene a = RandomClutter(3, o), b = RandomClutter(3, o), c = RandomClutter(4, o);
  ASSERT_EQ(a.objects.size(), 8u);
  EXPECT_EQ(a.ToYaml(), b.ToYaml());
  EXPECT_NE(a.ToYaml(), c.ToYaml());
  for (const auto& obj : a.objects) {
    EXPECT_GT((obj.shape.a.head<2>() - o.keep_clear[0]).norm(), 0.15);
  }
}

class Pipeline : public ::testing::Test {
 protected:
  static OfflinePipeline Make(const std::string& lut) {
    auto p = OfflinePipeline::Create(Scara(), std::nullopt, lut);
    EXPECT_TRUE(p.ok()) << p.status();
    auto scene = Scene::Load("scenes/scara-clutter.yaml");
    EXPECT_TRUE(scene.ok()) << scene.status();
    EXPECT_TRUE(p->SetScene(*scene, 1.5).ok());
    return *std::move(p);
  }
};

TEST_F(Pipeline, LutFileAndProjectorGiveTheSameCSpace) {
  const auto robot = Scara();
  const std::string lut = Dir() + "/scara.lut";
  lut::BuildOptions o;
  o.grid = *robot.reference_grid();
  ASSERT_TRUE(lut::BuildLut(robot, o, lut).ok());
  OfflinePipeline from_file = Make(lut), on_demand = Make("");
  EXPECT_STREQ(from_file.lut_kind(), "file");
  EXPECT_STREQ(on_demand.lut_kind(), "projector");
  ASSERT_EQ(from_file.obstacle().size(), on_demand.obstacle().size());
  EXPECT_TRUE(std::equal(from_file.obstacle().begin(), from_file.obstacle().end(),
                         on_demand.obstacle().begin()));
  EXPECT_EQ(from_file.maps().grid.distance, on_demand.maps().grid.distance);
  int64_t obstacles = 0;
  for (uint8_t v : on_demand.obstacle()) obstacles += v;
  EXPECT_GT(obstacles, 500);
  EXPECT_LT(obstacles, static_cast<int64_t>(on_demand.obstacle().size()) / 2);
  // A LUT of another grid / robot is refused by content hash.
  auto other = Scara();
  auto tool = robot::Part::Load("robots/tools/suction-gripper.yaml");
  ASSERT_TRUE(tool.ok());
  ASSERT_TRUE(other.Attach(*tool).ok());
  auto refused = OfflinePipeline::Create(std::move(other), std::nullopt, lut);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition) << refused.status();
}

TEST_F(Pipeline, EveryPlannerFindsAValidTimedPath) {
  OfflinePipeline dut = Make("");
  const auto& g = dut.maps().grid;
  for (const char* planner : {"skeleton", "astar-inflated", "rrtconnect", "prm"}) {
    auto r = dut.Plan(Deg(-110, 70), Deg(110, -70),
                      {.planner = planner, .delta = 2.0, .sampling_time_s = 0.5});
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_TRUE(r->found) << planner << ": " << r->reason;
    EXPECT_EQ(r->reason, "SUCCESS");
    ASSERT_GE(r->path.size(), 2u);
    for (const auto& q : r->path) ASSERT_EQ(g.occupancy[g.CellAtJoints(q)], 0) << planner;
    EXPECT_GT(r->min_clearance_cells, 0.0) << planner;
    EXPECT_GE(r->cum_clearance_cspace, r->min_clearance_cells) << planner;
    EXPECT_GT(r->cum_clearance_ws_m, 0.0) << planner;
    EXPECT_GE(r->cum_clearance_ws_m, r->min_clearance_ws_m) << planner;
    // At least the straight joint-space distance, and timed consistently with the limits.
    EXPECT_GE(r->length_rad, (Deg(110, -70) - Deg(-110, 70)).norm() - 1e-6) << planner;
    EXPECT_GT(r->travel_time_s, r->length_rad / std::sqrt(2.0) / 1.5) << planner;
    EXPECT_FALSE(r->trajectory.stopped_early) << planner;
    const std::string json = ReportJson(*r, dut.robot(), true);
    for (const char* key :
         {"\"found\":true", "\"waypoints\":[", "\"length_rad\":", "\"min_clearance_cells\":",
          "\"cum_clearance_cspace\":", "\"cum_clearance_ws_m\":", "\"travel_time_s\":",
          "\"plan_ms\":", "\"reason\":\"SUCCESS\""}) {
      EXPECT_NE(json.find(key), std::string::npos) << key;
    }
  }
}

TEST_F(Pipeline, SkeletonKeepsMoreClearanceThanInflatedAStar) {
  OfflinePipeline dut = Make("");
  auto skel = dut.Plan(Deg(-110, 70), Deg(110, -70), {.planner = "skeleton"});
  auto raw = dut.Plan(Deg(-110, 70), Deg(110, -70), {.planner = "skeleton", .taut = false});
  auto astar = dut.Plan(Deg(-110, 70), Deg(110, -70), {.planner = "astar-inflated"});
  ASSERT_TRUE(skel.ok() && raw.ok() && astar.ok());
  ASSERT_TRUE(skel->found && raw->found && astar->found);
  EXPECT_GT(skel->cum_clearance_cspace, astar->cum_clearance_cspace);
  EXPECT_GT(raw->cum_clearance_cspace, astar->cum_clearance_cspace);
  EXPECT_GE(astar->result.length, 0.0);
  EXPECT_LE(astar->result.length, raw->result.length + 1e-9);  // A* is the shortest grid path
  // Pulled taut: shorter than on the skeleton, no slower, and never nearer than the saturation
  // clearance (1.5 / 0.5)^2 = 9 cells where the skeleton was farther.
  EXPECT_LT(skel->result.length, raw->result.length);
  EXPECT_LE(skel->travel_time_s, raw->travel_time_s);
  EXPECT_GE(skel->result.min_clearance, std::min(9.0, raw->result.min_clearance) - 1e-9);
}

// "Pulled taut where that costs no speed" holds on the final (smoothed, timed) trajectory: the
// issue's Baxter case, where the taut path used to time 1.693 s against the raw path's 1.555 s.
TEST(TautPath, BaxterTableTautIsNoSlowerThanRaw) {
  auto robot = robot::RobotModel::Load("robots/baxter-right.yaml");
  auto scene = Scene::Load("scenes/baxter-table.yaml");
  ASSERT_TRUE(robot.ok() && scene.ok());
  const std::string cached = "out/luts/baxter-right.lut";
  auto p =
      OfflinePipeline::Create(*robot, std::nullopt, std::filesystem::exists(cached) ? cached : "");
  if (!p.ok()) p = OfflinePipeline::Create(*robot, std::nullopt, "");  // a stale cache
  ASSERT_TRUE(p.ok()) << p.status();
  ASSERT_TRUE(p->SetScene(*scene, 1.5).ok());
  const Eigen::VectorXd start = Eigen::Vector4d(-40, -30, 0, 70) * kDeg,
                        goal = Eigen::Vector4d(40, -30, 0, 70) * kDeg;
  auto taut = p->Plan(start, goal, {.planner = "skeleton", .workspace_clearance = false});
  auto raw =
      p->Plan(start, goal, {.planner = "skeleton", .taut = false, .workspace_clearance = false});
  ASSERT_TRUE(taut.ok() && raw.ok());
  ASSERT_TRUE(taut->found && raw->found) << taut->reason << " / " << raw->reason;
  EXPECT_LE(taut->travel_time_s, raw->travel_time_s + 1e-3);
  std::cout << "baxter-table taut " << taut->travel_time_s << " s (taut path kept: " << taut->taut
            << "), raw " << raw->travel_time_s << " s\n";
}

// The same rule over seeded random SCARA clutter, both directions.
TEST(TautPath, RandomScenesTautIsNoSlowerThanRaw) {
  auto p = OfflinePipeline::Create(Scara(), std::nullopt, "");
  ASSERT_TRUE(p.ok()) << p.status();
  ClutterOptions clutter;
  clutter.objects = 10;
  clutter.tall_share = 0.0;
  const Eigen::VectorXd qa = Deg(-110, 70), qb = Deg(110, -70);
  int compared = 0, raw_kept = 0;
  for (uint32_t seed = 2000; seed < 2016; ++seed) {
    ASSERT_TRUE(p->SetScene(RandomClutter(seed, clutter), 1.5).ok());
    for (int dir = 0; dir < 2; ++dir) {
      const Eigen::VectorXd& from = dir == 0 ? qa : qb;
      const Eigen::VectorXd& to = dir == 0 ? qb : qa;
      auto taut = p->Plan(from, to, {.planner = "skeleton", .workspace_clearance = false});
      auto raw =
          p->Plan(from, to, {.planner = "skeleton", .taut = false, .workspace_clearance = false});
      ASSERT_TRUE(taut.ok() && raw.ok());
      ASSERT_EQ(taut->found, raw->found) << "seed " << seed;
      if (!raw->found) continue;
      ++compared;
      raw_kept += taut->taut ? 0 : 1;
      EXPECT_LE(taut->travel_time_s, raw->travel_time_s + 1e-3)
          << "seed " << seed << " dir " << dir;
    }
  }
  std::cout << compared << " plans compared, raw path kept in " << raw_kept << "\n";
  EXPECT_GE(compared, 8);
}

TEST_F(Pipeline, ReportsCollisionAndBadInput) {
  OfflinePipeline dut = Make("");
  const auto& g = dut.maps().grid;
  int64_t blocked = -1;
  for (int64_t c = 0; c < g.topology.Cells() && blocked < 0; ++c) {
    if (g.occupancy[c]) blocked = c;
  }
  ASSERT_GE(blocked, 0);
  auto r = dut.Plan(g.JointsOfCell(blocked), Deg(110, -70), {.planner = "skeleton"});
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->found);
  EXPECT_EQ(r->reason.rfind("START_IN_COLLISION", 0), 0u) << r->reason;
  EXPECT_NE(ReportJson(*r, dut.robot(), false).find("\"found\":false"), std::string::npos);
  EXPECT_FALSE(dut.Plan(Deg(0, 0), Deg(1, 1), {.planner = "dijkstra"}).ok());
  EXPECT_FALSE(PlanningJointsFromUser(dut.robot(), {1, 2, 3}).ok());
}

TEST_F(Pipeline, RendersAPng) {
  OfflinePipeline dut = Make("");
  auto r = dut.Plan(Deg(-110, 70), Deg(110, -70), {.planner = "skeleton"});
  ASSERT_TRUE(r.ok() && r->found);
  auto skel = dut.Skeleton(2.0);
  ASSERT_TRUE(skel.ok());
  int64_t on = 0;
  for (uint8_t v : *skel) on += v;
  EXPECT_GT(on, 100);
  const std::string png = Dir() + "/c.png";
  ASSERT_TRUE(RenderCSpacePng({.grid = &dut.maps().grid,
                               .obstacle = dut.obstacle(),
                               .human = dut.human(),
                               .skeleton = *skel,
                               .path = r->result.cells,
                               .start = r->result.cells.front(),
                               .goal = r->result.cells.back(),
                               .title = "test"},
                              png)
                  .ok());
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  EXPECT_GE(img.cols, dut.maps().grid.topology.Dim(0) * 2);
}

}  // namespace
}  // namespace ilot::scene
