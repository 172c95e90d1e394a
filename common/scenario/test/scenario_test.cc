#include "ilot/scenario/scenario.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include "ilot/scenario/cell_simulator.h"
#include "ilot/scenario/perception_rig.h"
#include "ilot/scenario/rawlog.h"
#include "ilot/scenario/scenario_yaml.h"

namespace ilot::scenario {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A small, fast scenario: SCARA on a table, one 160x120 ToF, a LiDAR, a walking person.
std::string SmallYaml(const std::string& extra = "") {
  return R"(
name: small
seed: 5
robot:
  model: ../../../robots/abb-irb910sc-3d.yaml
  base: {xyz: [0, 0, 0.95]}
  initial: {q1: 0, q2: 0, q3: -0.05}
grid: {origin: [-0.6, -0.6, 0.0], cell: 0.05, dims: [40, 30, 30]}
background:
  - {name: floor, type: box, center: [0, 0, -0.05], size: [6, 6, 0.1]}
  - {name: table, type: box, center: [0, 0, 0.73], size: [0.9, 0.7, 0.04]}
movables:
  - name: cart
    solids: [{type: box, center: [0, 0, 0.4], size: [0.5, 0.4, 0.8]}]
    schedule:
      - {t_s: 0, xy: [1.2, -0.4], present: false}
      - {t_s: 1, xy: [1.2, -0.4]}
      - {t_s: 2, xy: [1.2, 0.4]}
      - {t_s: 3, xy: [1.2, 0.4], present: false}
zones:
  - {name: near, kind: robot_only, polygon: [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]}
  - {name: far, kind: human_only, polygon: [[0.5, -1.5], [2.5, -1.5], [2.5, 1.5], [0.5, 1.5]]}
stations:
  - {name: a, joints: {q1: -60, q2: 30, q3: -0.1}}
  - {name: b, joints: {q1: 60, q2: -30, q3: -0.1}}
sensors:
  - {name: tof, type: tof, width: 160, height: 120, fx: 140, fy: 140, xyz: [-0.5, 0, 2.2],
     look_at: [0.6, 0, 0.6], rate_hz: 15, noise_m: 0.005, dropout: 0.01}
  - {name: rgb, type: rgb, registered_to: tof, rate_hz: 15}
  - {name: lidar, type: lidar, xy: [-0.55, 0], height: 0.2, increment_deg: 1.0, rate_hz: 10}
people:
  - name: walker
    script:
      - {type: walk, waypoints: [[2.0, 0.0], [0.7, 0.0]], speed: 1.0, final_heading_deg: 180}
      - {type: reach, position: [0.7, 0.0], heading_deg: 180, period_s: 2, reach_s: 1.5, reach_max: 0.6}
)" + extra;
}

// Sources live in common/scenario/test/, so "../../../robots" resolves from a fake file path there.
constexpr const char* kFakeSource = "common/scenario/test/small.yaml";

Scenario Small(const std::string& extra = "") {
  absl::StatusOr<Scenario> sc = Scenario::Parse(SmallYaml(extra), kFakeSource);
  EXPECT_TRUE(sc.ok()) << sc.status();
  return *std::move(sc);
}

TEST(Scenario, ShippedScenariosLoad) {
  for (const char* name : {"scara-table", "baxter-table", "cooking-island"}) {
    absl::StatusOr<Scenario> sc = Scenario::Load(std::string("scenarios/") + name + ".yaml");
    ASSERT_TRUE(sc.ok()) << sc.status();
    EXPECT_EQ(sc->name, name);
    EXPECT_FALSE(sc->sensors.empty());
    EXPECT_FALSE(sc->people.empty());
    EXPECT_FALSE(sc->background.empty());
    EXPECT_TRUE(sc->cycle.has_value());
    // The robot's initial configuration and every station lie inside the perception grid.
    const grid::WorkspaceGrid& spec = sc->grid;
    for (const auto& st : sc->stations) {
      const Eigen::Vector3d p =
          (sc->X_W0().inverse() * sc->X_W_R * sc->robot.Flange(st.q)).translation();
      EXPECT_TRUE(spec.CellOf(p).has_value())
          << name << " station " << st.name << " at " << p.transpose();
    }
  }
  absl::StatusOr<Scenario> ci = Scenario::Load("scenarios/cooking-island.yaml");
  ASSERT_TRUE(ci.ok());
  EXPECT_EQ(ci->people.size(), 2u);
  EXPECT_EQ(ci->movables.size(), 1u);
  EXPECT_EQ(ci->zones.size(), 4u);
}

TEST(Scenario, GridIsRobotCentred) {
  // No grid section: the robot's reference_grid, in the base frame (the Baxter LUT's grid).
  absl::StatusOr<Scenario> bx = Scenario::Load("scenarios/baxter-table.yaml");
  ASSERT_TRUE(bx.ok()) << bx.status();
  const auto& ref = *bx->robot.reference_grid();
  EXPECT_EQ(bx->grid.origin_0, ref.origin_0);
  EXPECT_EQ(bx->grid.cell_m, ref.cell_m);
  EXPECT_EQ(bx->grid.dims[0], ref.dims[0]);
  EXPECT_EQ(bx->grid.dims[1], ref.dims[1]);
  EXPECT_EQ(bx->grid.dims[2], ref.dims[2]);
  EXPECT_TRUE(bx->X_W0().translation().isApprox(Eigen::Vector3d(0.06, -0.26, 0.93), 1e-12));
  // Legacy grids (origin in the cell frame) of an unrotated base are moved into frame 0 ...
  const Scenario small = Small();
  EXPECT_TRUE(small.grid.origin_0.isApprox(Eigen::Vector3d(-0.6, -0.6, -0.95), 1e-12));
  const std::string text = SmallYaml();
  const std::string legacy = "grid: {origin: [-0.6, -0.6, 0.0], cell: 0.05, dims: [40, 30, 30]}";
  ASSERT_NE(text.find(legacy), std::string::npos);
  auto with = [&](const std::string& grid, const std::string& base) {
    std::string t = text;
    t.replace(t.find(legacy), legacy.size(), grid);
    const std::string b = "base: {xyz: [0, 0, 0.95]}";
    t.replace(t.find(b), b.size(), base);
    return Scenario::Parse(t, kFakeSource);
  };
  auto same =
      with("grid: {frame: base, origin: [-0.6, -0.6, -0.95], cell: 0.05, dims: [40, 30, 30]}",
           "base: {xyz: [0, 0, 0.95]}");
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_EQ(same->grid.origin_0, small.grid.origin_0);
  // ... but a rotated base needs a base-frame grid.
  auto rotated = with(legacy, "base: {xyz: [0, 0, 0.95], rpy_deg: [0, 0, 30]}");
  ASSERT_FALSE(rotated.ok());
  EXPECT_NE(std::string(rotated.status().message()).find("frame: base"), std::string::npos)
      << rotated.status();
  auto bad = with("grid: {frame: world, origin: [0, 0, 0], cell: 0.05, dims: [4, 4, 4]}",
                  "base: {xyz: [0, 0, 0.95]}");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("grid.frame"), std::string::npos)
      << bad.status();
  // A rotated, raised base: sensors, background and robot land in the base-frame grid where
  // they are in the cell. The LiDAR sees the floor-standing pillar; ToF sees the table top.
  auto yawed =
      with("grid: {frame: base, origin: [-1.0, -1.0, -0.95], cell: 0.05, dims: [40, 40, 30]}",
           "base: {xyz: [0.5, 0, 0.95], rpy_deg: [0, 0, -45]}");
  ASSERT_TRUE(yawed.ok()) << yawed.status();
  auto rig = PerceptionRig::Create(*yawed);
  ASSERT_TRUE(rig.ok()) << rig.status();
  const auto& spec = (*rig)->grid().spec();
  const Eigen::Isometry3d X_0W = yawed->X_W0().inverse();
  for (const std::uint32_t c : BackgroundCells(*yawed, spec)) {
    // Every background cell centre is near a background solid in W.
    EXPECT_GE(yawed->StaticScene().FindContaining((*rig)->X_W0() * spec.Center(c),
                                                  sim::Label::kBackground, 2.61 * spec.cell_m),
              0);
  }
  // The robot's own volumes are labelled robot at their base-frame place.
  sensors::SensorBundle j;
  j.stamp_ns = 1;
  j.joints = sensors::JointState{1, yawed->q_initial};
  ASSERT_TRUE((*rig)->Feed(j).ok());
  auto sim = *CellSimulator::Create(*yawed);
  for (int i = 0; i < 10; ++i) {
    for (const sensors::SensorBundle& b : sim->Step(0.05)) ASSERT_TRUE((*rig)->Feed(b).ok());
  }
  const auto shapes0 = yawed->RobotShapes0(yawed->q_initial);
  const auto shapesW = yawed->RobotShapesW(yawed->q_initial);
  ASSERT_FALSE(shapes0.empty());
  EXPECT_TRUE((X_0W * shapesW[0].a).isApprox(shapes0[0].a, 1e-9));
  std::size_t robot_hits = 0, robot_cells = 0;
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    if ((*rig)->grid().label(c) != perception::CellLabel::kRobot) continue;
    ++robot_cells;
    for (const auto& cap : RobotCapsules(shapes0)) {
      const Eigen::Vector3d p = spec.Center(c), ab = cap.b_W - cap.a_W;
      const double t = ab.squaredNorm() > 0
                           ? std::clamp((p - cap.a_W).dot(ab) / ab.squaredNorm(), 0.0, 1.0)
                           : 0.0;
      if ((p - cap.a_W - t * ab).norm() <= cap.radius_m + 0.08 + spec.cell_m) {
        ++robot_hits;
        break;
      }
    }
  }
  EXPECT_GT(robot_cells, 5u);
  EXPECT_EQ(robot_hits, robot_cells);
  // Ground-truth people in frame 0: the walker's occupied cells are where the truth has them
  // (wrong camera / LiDAR extrinsics would put them, and the floor and table, elsewhere).
  const GroundTruth truth = sim->Truth();
  const auto humans0 = HumanCapsules0(*yawed, truth);
  ASSERT_FALSE(truth.people.empty());
  EXPECT_TRUE((X_0W * truth.people[0].capsules_W[0].a_W).isApprox(humans0[0].a_W, 1e-12));
  std::size_t occupied = 0, near_person = 0;
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    const auto l = (*rig)->grid().label(c);
    if (l != perception::CellLabel::kObstacle && l != perception::CellLabel::kHuman) continue;
    ++occupied;
    const Eigen::Vector3d p = spec.Center(c);
    for (const auto& cap : humans0) {
      const Eigen::Vector3d ab = cap.b_W - cap.a_W;
      const double t = ab.squaredNorm() > 0
                           ? std::clamp((p - cap.a_W).dot(ab) / ab.squaredNorm(), 0.0, 1.0)
                           : 0.0;
      if ((p - cap.a_W - t * ab).norm() <= cap.radius_m + 0.25) {
        ++near_person;
        break;
      }
    }
  }
  EXPECT_GT(occupied, 10u);
  EXPECT_GE(near_person * 10, occupied * 9) << near_person << " of " << occupied;
  // A tilted base cannot carry the grid.
  auto tilted =
      with("grid: {frame: base, origin: [-1.0, -1.0, -0.95], cell: 0.05, dims: [40, 40, 30]}",
           "base: {xyz: [0, 0, 0.95], rpy_deg: [20, 0, 0]}");
  ASSERT_TRUE(tilted.ok()) << tilted.status();
  EXPECT_EQ(PerceptionRig::Create(*tilted).status().code(), absl::StatusCode::kInvalidArgument);
}

// The perception capsules of a box enclose it and are tight: for the SCARA's link 1 (0.40 x 0.14 x
// 0.10 m) two capsules of radius 6.1 cm instead of one of 8.6 cm; rotated boxes too.
TEST(RobotCapsules, EncloseBoxesTightly) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (const robot::Shape& box : {robot::Shape::Box({0.1, 0.2, 0.3}, {0.20, 0.07, 0.05}),
                                  robot::Shape::Box({0.0, 0.0, 0.0}, {0.05, 0.3, 0.05}, R),
                                  robot::Shape::Box({0.0, 0.0, 0.0}, {0.02, 0.09, 0.2}, R)}) {
    const std::vector<perception::Capsule> caps = RobotCapsules({box});
    ASSERT_FALSE(caps.empty());
    double radius = 0.0;
    for (const auto& c : caps) radius = std::max(radius, c.radius_m);
    std::vector<double> h{box.half.x(), box.half.y(), box.half.z()};
    std::sort(h.begin(), h.end());
    EXPECT_LE(radius, std::hypot(h[0], h[1]) + 1e-12);
    // Points on the box's surface and corners lie in some capsule.
    for (int ix = -2; ix <= 2; ++ix) {
      for (int iy = -2; iy <= 2; ++iy) {
        for (int iz = -2; iz <= 2; ++iz) {
          const Eigen::Vector3d p =
              box.a + box.rotation * Eigen::Vector3d(ix * box.half.x() / 2, iy * box.half.y() / 2,
                                                     iz * box.half.z() / 2);
          double d = 1e9;
          for (const auto& c : caps) {
            const Eigen::Vector3d ab = c.b_W - c.a_W;
            const double t = std::clamp((p - c.a_W).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
            d = std::min(d, (p - c.a_W - t * ab).norm() - c.radius_m);
          }
          EXPECT_LE(d, 1e-9) << p.transpose();
        }
      }
    }
  }
  const auto link1 = RobotCapsules({robot::Shape::Box({0, 0, 0}, {0.20, 0.07, 0.05})});
  ASSERT_EQ(link1.size(), 2u);
  EXPECT_NEAR(link1[0].radius_m, 0.061, 5e-4);
}

TEST(Scenario, ParsesFieldsAndUnits) {
  const Scenario sc = Small();
  ASSERT_EQ(sc.stations.size(), 2u);
  EXPECT_NEAR(sc.stations[0].q[0], -60 * kDeg, 1e-12);
  EXPECT_NEAR(sc.stations[0].q[2], -0.1, 1e-12);  // prismatic: metres
  ASSERT_EQ(sc.sensors.size(), 3u);
  EXPECT_EQ(sc.sensors[1].registered_to, 0);
  EXPECT_EQ(sc.sensors[1].rgb.K.width, 160);
  EXPECT_NEAR(sc.sensors[0].tof.K.cu, 79.5, 1e-12);  // default centre
  EXPECT_NEAR(sc.sensors[2].lidar.X_WL.translation().z(), 0.2, 1e-12);
  EXPECT_EQ(sc.sensors[2].lidar.num_beams(), 271);
  // look_at: the optical axis points at the target.
  const Eigen::Isometry3d& X = sc.sensors[0].tof.X_WC;
  const Eigen::Vector3d to = (Eigen::Vector3d(0.6, 0, 0.6) - X.translation()).normalized();
  EXPECT_NEAR(X.linear().col(2).dot(to), 1.0, 1e-12);
  EXPECT_NEAR(X.linear().determinant(), 1.0, 1e-12);
  EXPECT_EQ(sc.zones[0].kind, ZoneKind::kRobotOnly);
  EXPECT_TRUE(sc.zones[0].Contains({0.1, 0.1, 1.0}));
  EXPECT_FALSE(sc.zones[0].Contains({0.1, 0.1, 3.0}));
  // Different sensors get different noise seeds.
  EXPECT_NE(sc.sensors[0].tof.seed, sc.sensors[2].lidar.seed);
}

// Stations may declare what they are for and a straight approach (issue 14).
TEST(Scenario, StationApproachFieldsAndErrors) {
  std::string text = SmallYaml();
  const std::string from = "{name: b, joints: {q1: 60, q2: -30, q3: -0.1}}";
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  auto with = [&](const std::string& b) {
    std::string t = text;
    t.replace(at, from.size(), b);
    return Scenario::Parse(t, kFakeSource);
  };
  auto ok = with(
      "{name: b, joints: {q1: 60, q2: -30, q3: -0.1}, kind: pick, approach: {direction: [0, 0, "
      "-2], distance_m: 0.08}}");
  ASSERT_TRUE(ok.ok()) << ok.status();
  const Station& b = ok->stations[1];
  EXPECT_EQ(b.kind, StationKind::kPick);
  ASSERT_TRUE(b.approach.has_value());
  EXPECT_NEAR(b.approach->direction.z(), -1.0, 1e-12);  // normalised
  EXPECT_NEAR(b.approach->distance_m, 0.08, 1e-12);
  EXPECT_NEAR(b.ApproachDirection0(ok->robot)->z(), -1.0, 1e-12);
  EXPECT_FALSE(ok->stations[0].approach.has_value());  // old stations stay as they were
  EXPECT_EQ(ok->stations[0].kind, StationKind::kVia);
  // Tool frame: resolved by the flange orientation at the station.
  auto tool = with(
      "{name: b, joints: {q1: 60, q2: -30, q3: -0.1}, approach: {direction: [0, 0, 1], "
      "distance_m: 0.05, frame: tool}}");
  ASSERT_TRUE(tool.ok()) << tool.status();
  EXPECT_NEAR(tool->stations[1].ApproachDirection0(tool->robot)->norm(), 1.0, 1e-12);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"approach: {direction: [0, 0, 0], distance_m: 0.1}", "approach.direction: must not be zero"},
      {"approach: {direction: [0, 0, -1], distance_m: -0.1}", "approach.distance_m: must be > 0"},
      {"approach: {direction: [0, 0, -1], distance_m: .nan}",
       "approach.distance_m: must be a finite number"},
      {"approach: {direction: [0, 0, -1], distance_m: .inf}",
       "approach.distance_m: must be a finite number"},
      {"approach: {direction: [0, 0, -1], distance_m: 2}", "approach.distance_m: 2 m is more"},
      {"approach: {direction: [0, .nan, -1], distance_m: 0.1}", "approach.direction"},
      {"approach: {direction: [0, -1], distance_m: 0.1}", "approach.direction"},
      {"approach: {direction: [0, 0, -1]}", "approach.distance_m: required field is missing"},
      {"approach: {direction: [0, 0, -1], distance_m: 0.1, frame: world}",
       "approach.frame: expected base or tool"},
      {"approach: {direction: [0, 0, -1], distance: 0.1}", "approach.distance: unknown field"},
      {"approach: 3", "approach: expected {direction"},
      {"kind: grab", "kind: expected pick, place or via"},
  };
  for (const auto& [field, want] : bad) {
    auto sc = with("{name: b, joints: {q1: 60, q2: -30, q3: -0.1}, " + field + "}");
    ASSERT_FALSE(sc.ok()) << field;
    const std::string msg(sc.status().message());
    EXPECT_NE(msg.find("stations[1]." + want), std::string::npos) << "got: " << msg;
    EXPECT_EQ(msg.rfind(std::string(kFakeSource) + ":", 0), 0u) << msg;  // file:line:col
  }
}

TEST(Scenario, MovableSchedule) {
  const Scenario sc = Small();
  const Movable& cart = sc.movables[0];
  EXPECT_FALSE(cart.PoseAt(0.5).has_value());
  ASSERT_TRUE(cart.PoseAt(1.5).has_value());
  EXPECT_NEAR(cart.PoseAt(1.5)->translation().y(), 0.0, 1e-12);  // halfway
  EXPECT_NEAR(cart.PoseAt(2.5)->translation().y(), 0.4, 1e-12);  // parked
  EXPECT_FALSE(cart.PoseAt(3.5).has_value());
}

struct BadCase {
  std::string extra_or_replace;  // appended YAML (or a replacement of `from`)
  std::string from;
  std::string expect;  // substring of the error
};

TEST(Scenario, ErrorsNameFileLineAndField) {
  const std::vector<BadCase> cases = {
      {"bogus: 1\n", "", "small.yaml:36:1: (top).bogus: unknown field"},
      {"rate_hz: 15, noise_m", "rate_hz: 15, noise_m: 0.005",
       "sensors[0].noise_m: expected a number"},
      {"q1: -200", "q1: -60", "stations[0].joints.q1: -200 deg outside the joint limits"},
      {"type: cone", "type: box, center: [0, 0, 0.73]", "background[1].type: unknown solid 'cone'"},
      {"registered_to: nope", "registered_to: tof",
       "sensors[1].registered_to: no ToF sensor named 'nope'"},
      {"{t_s: 0.5, xy: [1.2, 0.4]}", "{t_s: 2, xy: [1.2, 0.4]}",
       "movables[0].schedule[2].t_s: schedule times must increase"},
      {"kind: robot_ony", "kind: robot_only", "zones[0].kind: unknown zone kind 'robot_ony'"},
      {"fx: -140", "fx: 140", "sensors[0].fx: must be > 0"},
      {"model: ../../../robots/nope.yaml", "model: ../../../robots/abb-irb910sc-3d.yaml",
       "robot.model: cannot open"},
      {"rate_Hz: 15, noise_m: 0.005", "rate_hz: 15, noise_m: 0.005",
       "sensors[0].rate_hz: required field is missing"},
      {"type: box, robot_body: 3, center: [0, 0, 0.73]", "type: box, center: [0, 0, 0.73]",
       "background[1].robot_body"},
  };
  for (const BadCase& c : cases) {
    std::string text = SmallYaml();
    if (c.from.empty()) {
      text += c.extra_or_replace;
    } else {
      const auto at = text.find(c.from);
      ASSERT_NE(at, std::string::npos) << c.from;
      text.replace(at, c.from.size(), c.extra_or_replace);
    }
    absl::StatusOr<Scenario> sc = Scenario::Parse(text, kFakeSource);
    ASSERT_FALSE(sc.ok()) << c.expect;
    EXPECT_EQ(sc.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(sc.status().message()).find(c.expect), std::string::npos)
        << "got: " << sc.status().message() << "\nwant: " << c.expect;
    EXPECT_EQ(std::string(sc.status().message()).rfind(kFakeSource, 0), 0u)
        << sc.status().message();
  }
  // A wander in an unknown zone names the step.
  std::string text = SmallYaml();
  text.replace(text.find("{type: walk, waypoints"), 0,
               "{type: wander, zone: nowhere, duration_s: 1}\n      - ");
  absl::StatusOr<Scenario> sc = Scenario::Parse(text, kFakeSource);
  ASSERT_FALSE(sc.ok());
  EXPECT_NE(
      std::string(sc.status().message()).find("people[0].script[0].zone: no zone named 'nowhere'"),
      std::string::npos)
      << sc.status().message();
}

// Physical ranges (scenarios/README.md "Limits"): a grid cell of 1e-9 m crashed OctoMap, a
// rate of 1e9 Hz turned a render into minutes; both and their kin are refused at load.
TEST(Scenario, PhysicalRangesAreCheckedAtLoad) {
  const std::vector<BadCase> cases = {
      {"cell: 1e-9", "cell: 0.05", "grid.cell: 1e-09 m is outside [0.001, 1] m"},
      {"cell: 5", "cell: 0.05", "grid.cell: 5 m is outside [0.001, 1] m"},
      {"origin: [-0.6, -1e300, 0.0]", "origin: [-0.6, -0.6, 0.0]", "grid.origin[1]: -1e+300 m"},
      {"rate_hz: 1e9, noise_m", "rate_hz: 15, noise_m", "sensors[0].rate_hz: 1e+09 Hz is outside"},
      {"rate_hz: 1e9}", "rate_hz: 10}", "sensors[2].rate_hz: 1e+09 Hz is outside [0.1, 200] Hz"},
      {"speed: 1e6", "speed: 1.0", "people[0].script[0].speed: 1e+06 m/s is outside [0.01, 5]"},
      {"size: [0.9, 0.7, 1e308]", "size: [0.9, 0.7, 0.04]", "background[1].size[2]: 1e+308 m"},
      {"center: [0, 1e9, 0.73]", "center: [0, 0, 0.73]", "background[1].center[1]: 1e+09 m"},
      {"xyz: [-0.5, 0, 2e6]", "xyz: [-0.5, 0, 2.2]", "sensors[0].xyz[2]: 2e+06 m is outside"},
      {"height: 1e9", "height: 0.2", "sensors[2].height: 1e+09 m is outside"},
      {"rate_hz: 15, noise_m: 0.005, dropout: 0.01, max_range_m: 1e12",
       "rate_hz: 15, noise_m: 0.005, dropout: 0.01", "sensors[0].max_range_m: 1e+12 m"},
  };
  for (const BadCase& c : cases) {
    std::string text = SmallYaml();
    const auto at = text.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    text.replace(at, c.from.size(), c.extra_or_replace);
    absl::StatusOr<Scenario> sc = Scenario::Parse(text, kFakeSource);
    ASSERT_FALSE(sc.ok()) << c.expect;
    EXPECT_EQ(sc.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(sc.status().message()).find(c.expect), std::string::npos)
        << "got: " << sc.status().message() << "\nwant: " << c.expect;
  }
  // The edges of the ranges pass.
  std::string edge = SmallYaml();
  edge.replace(edge.find("rate_hz: 10}"), 12, "rate_hz: 200}");
  edge.replace(edge.find("speed: 1.0"), 10, "speed: 5");
  EXPECT_TRUE(Scenario::Parse(edge, kFakeSource).ok());
}

TEST(ScenarioYaml, SectionsReadOnTheirOwn) {
  auto zone = util::ReadYaml<Zone>(
      "{name: bench, kind: collaborative, polygon: [[0, 0], [1, 0], [1, 1]], z: [0.5, 1.5]}",
      "z.yaml", [](const util::YamlReader& rd, const YAML::Node& root) {
        return yaml::ReadZone(rd, root, "zone");
      });
  ASSERT_TRUE(zone.ok()) << zone.status();
  EXPECT_EQ(zone->kind, ZoneKind::kCollaborative);
  EXPECT_EQ(zone->polygon_W.size(), 3u);
  EXPECT_EQ(zone->z_max_m, 1.5);
  auto bad_zone =
      util::ReadYaml<Zone>("{name: bench, kind: collaborative, polygon: [[0, 0], [1, x], [1, 1]]}",
                           "z.yaml", [](const util::YamlReader& rd, const YAML::Node& root) {
                             return yaml::ReadZone(rd, root, "zone");
                           });
  ASSERT_FALSE(bad_zone.ok());
  EXPECT_NE(bad_zone.status().message().find("z.yaml:1:58: zone.polygon[1]: expected a number"),
            std::string::npos)
      << bad_zone.status();
  // The grid section: base frame as given, cell frame moved into frame 0 by the base offset.
  const Scenario sc = Small();
  auto grid_of = [&](const std::string& text) {
    return util::ReadYaml<grid::WorkspaceGrid>(
        text, "g.yaml", [&](const util::YamlReader& rd, const YAML::Node& root) {
          return yaml::ReadGrid(rd, root, sc.robot, sc.X_W0());
        });
  };
  auto base = grid_of("grid: {frame: base, origin: [-1, -1, -1], cell: 0.1, dims: [20, 20, 10]}");
  ASSERT_TRUE(base.ok()) << base.status();
  EXPECT_EQ(base->origin_0, Eigen::Vector3d(-1, -1, -1));
  EXPECT_EQ(base->dims, (std::array<int, 3>{20, 20, 10}));
  auto cell = grid_of("grid: {origin: [-1, -1, 0], cell: 0.1, dims: [20, 20, 10]}");
  ASSERT_TRUE(cell.ok()) << cell.status();
  EXPECT_TRUE(cell->origin_0.isApprox(Eigen::Vector3d(-1, -1, 0) - sc.X_W0().translation()));
  auto huge = grid_of("grid: {frame: base, origin: [0, 0, 0], cell: 0.1, dims: [1000, 1000, 100]}");
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.status().message().find("grid.dims: more than"), std::string::npos)
      << huge.status();
  auto listed = grid_of("grid: {frame: [base], origin: [0, 0, 0], cell: 0.1, dims: [1, 1, 1]}");
  ASSERT_FALSE(listed.ok());
  EXPECT_NE(listed.status().message().find("g.yaml:1:15: grid.frame: expected a string"),
            std::string::npos)
      << listed.status();
}

TEST(Scenario, TypeErrorsAreStatusesNotExceptions) {
  struct Case {
    std::string from, to, expect;
  };
  const std::vector<Case> cases = {
      // A list used as a map key, a list where a name belongs, a string where a number belongs.
      {"initial: {q1: 0,", "initial: {[q1]: 0,", "robot.initial: expected a name"},
      {"{name: a, joints:", "{name: [a], joints:", "stations[0].name: expected a string"},
      {"speed: 1.0, final", "speed: fast, final", "people[0].script[0].speed: expected a number"},
      {"seed: 5", "seed: [5]", "(top).seed: expected an integer"},
  };
  for (const Case& c : cases) {
    std::string text = SmallYaml();
    ASSERT_NE(text.find(c.from), std::string::npos) << c.from;
    text.replace(text.find(c.from), c.from.size(), c.to);
    const absl::StatusOr<Scenario> sc = Scenario::Parse(text, kFakeSource);
    ASSERT_FALSE(sc.ok()) << c.to;
    EXPECT_EQ(sc.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(sc.status().message()).find(c.expect), std::string::npos)
        << "got: " << sc.status().message() << "\nwant: " << c.expect;
    EXPECT_EQ(std::string(sc.status().message()).rfind(std::string(kFakeSource) + ":", 0), 0u)
        << sc.status().message();
  }
}

TEST(CellSimulator, SensorRatesAndJointStates) {
  const Scenario sc = Small();
  auto sim = CellSimulator::Create(sc);
  ASSERT_TRUE(sim.ok()) << sim.status();
  int tof = 0, rgb = 0, lidar = 0, joints = 0;
  std::int64_t last = -1;
  for (int i = 0; i < 20; ++i) {  // 1 s in 50 ms steps
    for (const sensors::SensorBundle& b : (*sim)->Step(0.05)) {
      EXPECT_GT(b.stamp_ns, last);
      last = b.stamp_ns;
      joints += b.joints.has_value();
      for (const sensors::SensorFrame& f : b.frames) {
        EXPECT_EQ(f.stamp_ns, b.stamp_ns);
        tof += f.kind == sensors::SensorKind::kTof;
        rgb += f.kind == sensors::SensorKind::kRgb;
        lidar += f.kind == sensors::SensorKind::kLidar;
        if (f.kind == sensors::SensorKind::kTof) {
          EXPECT_EQ(f.depth.depth_m.size(), 160u * 120u);
        } else if (f.kind == sensors::SensorKind::kRgb) {
          EXPECT_EQ(f.bgr.cols, 160);
        } else {
          EXPECT_EQ(f.scan.ranges_m.size(), 271u);
        }
      }
    }
  }
  // [0, 1 s]: both ends included.
  EXPECT_EQ(tof, 16);
  EXPECT_EQ(rgb, 16);
  EXPECT_EQ(lidar, 11);
  EXPECT_EQ(joints, 101);
  EXPECT_EQ((*sim)->now_ns(), 1'000'000'000);
  EXPECT_FALSE(CellSimulator::Create(sc, {.joint_rate_hz = 50}).ok());
}

TEST(CellSimulator, DeterministicUnderSeed) {
  auto run = [](const Scenario& sc, int render_threads = 1) {
    auto sim = *CellSimulator::Create(sc, {.render_threads = render_threads});
    std::vector<float> all;
    for (int i = 0; i < 6; ++i) {
      for (const auto& b : sim->Step(0.1)) {
        for (std::size_t k = 1; k < b.frames.size(); ++k) {
          EXPECT_LT(b.frames[k - 1].sensor, b.frames[k].sensor);  // sensor order
        }
        for (const auto& f : b.frames) {
          all.insert(all.end(), f.depth.depth_m.begin(), f.depth.depth_m.end());
          all.insert(all.end(), f.scan.ranges_m.begin(), f.scan.ranges_m.end());
        }
      }
    }
    return all;
  };
  const Scenario a = Small();
  const std::vector<float> r1 = run(a), r2 = run(a);
  ASSERT_FALSE(r1.empty());
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(run(a, 3), r1);  // the sensors of one instant rendered in parallel: the same frames
  EXPECT_FALSE(CellSimulator::Create(a, {.render_threads = 0}).ok());
  std::string other = SmallYaml();
  other.replace(other.find("seed: 5"), 7, "seed: 6");
  const std::vector<float> r3 = run(*Scenario::Parse(other, kFakeSource));
  ASSERT_EQ(r1.size(), r3.size());
  EXPECT_NE(r1, r3);  // another seed, other noise
}

TEST(CellSimulator, TrajectorySpeedOverrideAndProtectiveStop) {
  const Scenario sc = Small();
  auto sim = *CellSimulator::Create(sc);
  const std::vector<double> goal = sc.stations[1].q;
  const std::vector<double> start = sim->joint_positions();
  ASSERT_TRUE(sim->SetTrajectory({{{2.0, goal}}, false}).ok());
  sim->Step(1.0);
  for (std::size_t j = 0; j < 3; ++j) {
    EXPECT_NEAR(sim->joint_positions()[j], 0.5 * (start[j] + goal[j]), 1e-9) << j;
  }
  // Half speed: one more second covers a quarter of the way.
  sim->SetSpeedOverride(0.5);
  sim->Step(1.0);
  EXPECT_NEAR(sim->joint_positions()[0], start[0] + 0.75 * (goal[0] - start[0]), 1e-9);
  EXPECT_NEAR(sim->joint_velocities()[0], 0.5 * (goal[0] - start[0]) / 2.0, 1e-6);
  // Protective stop holds the robot whatever the override.
  sim->SetSpeedOverride(1.0);
  sim->SetProtectiveStop(true);
  const std::vector<double> held = sim->joint_positions();
  sim->Step(0.7);
  EXPECT_EQ(sim->joint_positions(), held);
  EXPECT_EQ(sim->joint_velocities()[0], 0.0);
  sim->SetProtectiveStop(false);
  sim->Step(5.0);
  EXPECT_TRUE(sim->trajectory_done());
  for (std::size_t j = 0; j < 3; ++j) EXPECT_NEAR(sim->joint_positions()[j], goal[j], 1e-12);
  // Override is clamped to [0, 1].
  sim->SetSpeedOverride(7.0);
  EXPECT_EQ(sim->speed_override(), 1.0);
  sim->SetSpeedOverride(-1.0);
  EXPECT_EQ(sim->speed_override(), 0.0);

  // Rejections leave the current trajectory alone.
  std::vector<double> beyond = goal;
  beyond[0] = 3.0;  // > 140 degrees
  EXPECT_FALSE(sim->SetTrajectory({{{1.0, beyond}}, false}).ok());
  EXPECT_FALSE(sim->SetTrajectory({{{1.0, goal}, {1.0, goal}}, false}).ok());
  EXPECT_FALSE(sim->SetTrajectory({{{1.0, {0.0, 0.0}}}, false}).ok());
  EXPECT_FALSE(sim->SetTrajectory({{{0.0, goal}, {1.0, start}}, true}).ok());
  EXPECT_TRUE(sim->trajectory_done());
}

// A planner re-sends its plan faster than its first segment lasts; the plan's first points are
// where the robot already is: they count as reached, the robot goes on at once. Without it the
// robot would wait out their times at every re-send and never move.
TEST(CellSimulator, LeadingPointsWhereTheRobotIsCountAsReached) {
  const Scenario sc = Small();
  auto sim = *CellSimulator::Create(sc);
  const std::vector<double> start = sim->joint_positions(), goal = sc.stations[1].q;
  std::vector<double> near = start;
  near[0] += 0.5 * CellSimulator::kReachedTolerance;
  // {0.5 s: here, 1.5 s: goal} is {0 s: here, 1 s: goal}: after 0.5 s, half way.
  ASSERT_TRUE(sim->SetTrajectory({{{0.5, near}, {1.5, goal}}, false}).ok());
  sim->Step(0.5);
  EXPECT_NEAR(sim->joint_positions()[0], 0.5 * (start[0] + goal[0]), 1e-9);
  // Re-sent every 0.1 s, the same kind of plan still moves the robot: after 1 s it is past half
  // way (each re-send covers a tenth of what is left). Waiting out the first point's 0.2 s at
  // every re-send, it would never leave.
  auto again = *CellSimulator::Create(sc);
  for (int k = 0; k < 10; ++k) {
    ASSERT_TRUE(again->SetTrajectory({{{0.2, again->joint_positions()}, {1.2, goal}}, false}).ok());
    again->Step(0.1);
  }
  EXPECT_GT((again->joint_positions()[0] - start[0]) / (goal[0] - start[0]), 0.6);
  // A first point elsewhere is approached over its time, as before.
  auto far = *CellSimulator::Create(sc);
  ASSERT_TRUE(far->SetTrajectory({{{1.0, goal}}, false}).ok());
  far->Step(0.5);
  EXPECT_NEAR(far->joint_positions()[0], 0.5 * (start[0] + goal[0]), 1e-9);
}

TEST(CellSimulator, CycleLoopsBetweenStations) {
  const Scenario sc = *Scenario::Load("scenarios/scara-table.yaml");
  auto sim = *CellSimulator::Create(sc);
  const auto tr = *CellSimulator::CycleTrajectory(sc);
  EXPECT_TRUE(tr.loop);
  // pick (dwell) -> place (dwell) -> pick: 0, 0.5, 2.0, 2.5, 4.0
  ASSERT_EQ(tr.points.size(), 5u);
  EXPECT_NEAR(tr.points.back().t_s, 4.0, 1e-12);
  sim->Step(0.5);  // at pick (from the initial pose at t=0: the first point is at t=0)
  EXPECT_NEAR(sim->joint_positions()[0], sc.stations[0].q[0], 1e-9);
  sim->Step(2.0);  // at place
  EXPECT_NEAR(sim->joint_positions()[0], sc.stations[1].q[0], 1e-9);
  sim->Step(4.0);  // one full cycle later: same place
  EXPECT_NEAR(sim->joint_positions()[0], sc.stations[1].q[0], 1e-9);
  EXPECT_FALSE(sim->trajectory_done());
}

TEST(GroundTruth, ShapeCapsuleDistanceMatchesAnalytic) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d c(u(rng), u(rng), u(rng));
    const double r = 0.1 + 0.2 * std::abs(u(rng));
    const sim::Capsule cap{{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, 0.05};
    // Sphere vs capsule: |c - segment| - r - r_capsule.
    const double want = robot::PointSegmentDistance(c, cap.a_W, cap.b_W) - r - cap.radius_m;
    const double got = ShapeCapsuleDistance(robot::Shape::Sphere(c, r), cap);
    EXPECT_NEAR(got, std::max(want, -cap.radius_m), 1e-6);
  }
  // Box vs a capsule parallel to a face, 0.3 m above it.
  const robot::Shape box = robot::Shape::Box({0, 0, 0}, {0.5, 0.2, 0.1});
  EXPECT_NEAR(ShapeCapsuleDistance(box, {{-1, 0, 0.45}, {1, 0, 0.45}, 0.05}), 0.3, 1e-6);
  EXPECT_LE(ShapeCapsuleDistance(box, {{0.4, 0, 0.12}, {2, 0, 2}, 0.05}), 0.0);
}

TEST(GroundTruth, PersonApproachesRobotAndZones) {
  // The walker heads straight at the robot's table; put the robot's arm towards +x.
  Scenario sc = Small();
  auto sim = *CellSimulator::Create(sc);
  ASSERT_TRUE(sim->SetTrajectory({{{0.1, {0.0, 0.0, -0.05, 0.0}}}, false}).ok());
  sim->Step(0.01);
  const GroundTruth t0 = sim->Truth();
  ASSERT_EQ(t0.people.size(), 1u);
  EXPECT_EQ(t0.people[0].zone, 1);  // starts in the human-only zone
  EXPECT_EQ(t0.people[0].capsules_W.size(), 6u);
  EXPECT_FALSE(t0.contact);
  EXPECT_FALSE(t0.human_in_robot_only_zone);
  sim->Step(1.5);
  const GroundTruth t1 = sim->Truth();
  EXPECT_LT(t1.min_human_robot_distance_m, t0.min_human_robot_distance_m - 1.0);
  // The person stands at x = 0.7 reaching at 0.6 of horizontal: the SCARA (reach 0.55 m)
  // at x = 0.55 is close to the hand. Move the person's reach target onto the robot.
  sc.people[0].script = {sc.people[0].script.front()};
  sc.people[0].script[0].waypoints_W = {{0.2, 0.0}};
  auto sim2 = *CellSimulator::Create(sc);
  sim2->Step(0.01);
  EXPECT_TRUE(sim2->Truth().contact);
  EXPECT_TRUE(sim2->Truth().human_in_robot_only_zone);
  EXPECT_LE(sim2->Truth().min_human_robot_distance_m, 0.0);
}

TEST(CellSimulator, RendersScenarioContent) {
  const Scenario sc = Small();
  auto sim = *CellSimulator::Create(sc);
  sim->Step(1.5);  // cart present
  const sim::Scene s = sim->SceneNow();
  int robot = 0, human = 0, obstacle = 0;
  for (const auto& p : s.primitives()) {
    robot += p.label == sim::Label::kRobot;
    human += p.label == sim::Label::kHuman;
    obstacle += p.label == sim::Label::kObstacle;
  }
  EXPECT_EQ(robot, static_cast<int>(sc.robot.WorldShapes(sc.q_initial).size()));
  EXPECT_EQ(human, 6);
  EXPECT_EQ(obstacle, 1);
  // A robot shape sits on the table top, 0.2 m below frame 0 (the base column).
  EXPECT_GE(s.FindContaining({0.0, 0.0, 0.80}, sim::Label::kRobot), 0);
  sim->Step(2.0);  // cart gone
  int obstacles_later = 0;
  const sim::Scene later = sim->SceneNow();
  for (const auto& p : later.primitives()) obstacles_later += p.label == sim::Label::kObstacle;
  EXPECT_EQ(obstacles_later, 0);
}

bool SameUpdate(const perception::GridUpdate& a, const perception::GridUpdate& b) {
  if (a.stamp_ns != b.stamp_ns || a.changes != b.changes || a.people.size() != b.people.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.people.size(); ++i) {
    const auto &p = a.people[i], &q = b.people[i];
    if (p.id != q.id || p.position_W != q.position_W || p.velocity_W_mps != q.velocity_W_mps ||
        p.missed_frames != q.missed_frames || p.human_cells != q.human_cells) {
      return false;
    }
  }
  return true;
}

TEST(Rawlog, ReplayDrivesPerceptionLikeLive) {
  const Scenario sc = Small();
  const std::string path = testing::TempDir() + "/scenario_test_replay.ilotlog";
  std::vector<perception::GridUpdate> live;
  {
    auto sim = *CellSimulator::Create(sc);
    ASSERT_TRUE(
        sim->SetTrajectory({{{1.0, sc.stations[0].q}, {2.0, sc.stations[1].q}}, false}).ok());
    auto rig = *PerceptionRig::Create(sc);
    auto w = RawlogWriter::Create(path, sc);
    ASSERT_TRUE(w.ok()) << w.status();
    for (int i = 0; i < 40; ++i) {  // 2 s
      for (const sensors::SensorBundle& b : sim->Step(0.05)) {
        ASSERT_TRUE((*w)->Write(b).ok());
        auto up = rig->Feed(b);
        ASSERT_TRUE(up.ok()) << up.status();
        if (*up) live.push_back(**up);
      }
    }
    ASSERT_TRUE((*w)->Close().ok());
    // The live run saw the cart, the person and the moving robot.
    std::size_t changes = 0;
    for (const auto& u : live) changes += u.changes.size();
    EXPECT_GT(changes, 100u);
    EXPECT_GT(rig->grid().Count(perception::CellLabel::kRobot), 10u);
    EXPECT_GT(rig->grid().Count(perception::CellLabel::kObstacle) +
                  rig->grid().Count(perception::CellLabel::kHuman),
              10u);
  }
  ASSERT_EQ(live.size(), 31u + 21u - 11u);  // ToF 31 + LiDAR 21 stamps, 11 shared (every 0.2 s)

  auto r = RawlogReader::Open(path);
  ASSERT_TRUE(r.ok()) << r.status();
  absl::StatusOr<Scenario> replayed_sc = (*r)->LoadScenario();
  ASSERT_TRUE(replayed_sc.ok()) << replayed_sc.status();
  EXPECT_EQ(replayed_sc->robot.CanonicalText(), sc.robot.CanonicalText());
  auto rig = *PerceptionRig::Create(*replayed_sc);
  std::vector<perception::GridUpdate> replay;
  for (;;) {
    auto b = (*r)->Next();
    ASSERT_TRUE(b.ok()) << b.status();
    if (!*b) break;
    auto up = rig->Feed(**b);
    ASSERT_TRUE(up.ok()) << up.status();
    if (*up) replay.push_back(**up);
  }
  ASSERT_EQ(replay.size(), live.size());
  for (std::size_t i = 0; i < live.size(); ++i) {
    EXPECT_TRUE(SameUpdate(live[i], replay[i])) << "update " << i;
  }
}

// Found by tests/fuzz/ilotlog_fuzz (UBSan): a record with an empty joint vector or a scan of 0
// beams made the reader memcpy into an empty vector's null data().
TEST(Rawlog, EmptyJointStateAndScanRoundTrip) {
  const Scenario sc = Small();
  const std::string path = testing::TempDir() + "/scenario_test_empty.ilotlog";
  {
    auto w = *RawlogWriter::Create(path, sc);
    sensors::SensorBundle b;
    b.stamp_ns = 5;
    b.joints = sensors::JointState{5, {}};
    sensors::SensorFrame f;
    f.kind = sensors::SensorKind::kLidar;
    f.stamp_ns = 5;
    b.frames.push_back(f);
    ASSERT_TRUE(w->Write(b).ok());
    ASSERT_TRUE(w->Close().ok());
  }
  auto r = RawlogReader::Open(path);
  ASSERT_TRUE(r.ok()) << r.status();
  auto b = (*r)->Next();
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_TRUE(b->has_value());
  ASSERT_TRUE((*b)->joints.has_value());
  EXPECT_TRUE((*b)->joints->q.empty());
  ASSERT_EQ((*b)->frames.size(), 1u);
  EXPECT_TRUE((*b)->frames[0].scan.ranges_m.empty());
  auto end = (*r)->Next();
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(end->has_value());
}

TEST(Rawlog, CorruptionAndTruncationAreReported) {
  const Scenario sc = Small();
  const std::string path = testing::TempDir() + "/scenario_test_corrupt.ilotlog";
  {
    auto sim = *CellSimulator::Create(sc);
    auto w = *RawlogWriter::Create(path, sc);
    for (const auto& b : sim->Step(0.2)) ASSERT_TRUE(w->Write(b).ok());
    ASSERT_TRUE(w->Close().ok());
  }
  const auto size = std::filesystem::file_size(path);
  std::string bytes(size, '\0');
  {
    std::ifstream in(path, std::ios::binary);
    in.read(bytes.data(), static_cast<std::streamsize>(size));
  }
  auto write = [&](const std::string& b) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(b.data(), static_cast<std::streamsize>(b.size()));
  };
  auto drain = [&]() -> absl::Status {
    auto r = RawlogReader::Open(path);
    if (!r.ok()) return r.status();
    for (;;) {
      auto b = (*r)->Next();
      if (!b.ok()) return b.status();
      if (!*b) return absl::OkStatus();
    }
  };
  ASSERT_TRUE(drain().ok());
  std::string flipped = bytes;
  flipped[size - 100] = static_cast<char>(flipped[size - 100] ^ 0x5a);
  write(flipped);
  absl::Status st = drain();
  EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(std::string(st.message()).find("checksum mismatch"), std::string::npos) << st;
  write(bytes.substr(0, size - 7));
  st = drain();
  EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(std::string(st.message()).find("truncated"), std::string::npos) << st;
  write("NOTALOG!" + bytes.substr(8));
  EXPECT_EQ(drain().code(), absl::StatusCode::kDataLoss);
  std::string bad_header = bytes;
  bad_header[30] = static_cast<char>(bad_header[30] ^ 1);  // inside the scenario source text
  write(bad_header);
  EXPECT_EQ(drain().code(), absl::StatusCode::kDataLoss);
}

TEST(PerceptionRig, RejectsUnknownSensorsAndKindMismatch) {
  const Scenario sc = Small();
  auto rig = *PerceptionRig::Create(sc);
  sensors::SensorBundle b;
  b.stamp_ns = 1;
  b.frames.push_back({});
  b.frames[0].sensor = 9;
  EXPECT_EQ(rig->Feed(b).status().code(), absl::StatusCode::kInvalidArgument);
  b.frames[0].sensor = 2;  // the LiDAR, claimed to be a ToF frame
  b.frames[0].kind = sensors::SensorKind::kTof;
  EXPECT_EQ(rig->Feed(b).status().code(), absl::StatusCode::kInvalidArgument);
  b.frames[0].kind = sensors::SensorKind::kLidar;
  b.frames[0].scan.ranges_m.assign(5, 1.0f);  // wrong beam count: the grid refuses it
  EXPECT_FALSE(rig->Feed(b).ok());
  sensors::SensorBundle j;
  j.stamp_ns = 2;
  j.joints = sensors::JointState{2, {0.0}};
  EXPECT_FALSE(rig->Feed(j).ok());
  j.joints->q = sc.q_initial;
  auto ok = rig->Feed(j);
  ASSERT_TRUE(ok.ok());
  EXPECT_FALSE(ok->has_value());  // joint state only: nothing to fuse
  EXPECT_GT(BackgroundCells(sc, rig->grid().spec()).size(), 100u);
}

// The robot's own structure is no obstacle: the cells touching its fixed bodies (frame 0, as the
// LUT tests a cell: centre within the circumscribed radius) and those of `robot_body` solids
// (Baxter's torso, pedestal, head and parked arm) are labelled robot, never background. Drawn as
// background they touched every configuration and refused every plan.
TEST(PerceptionRig, TheRobotsOwnBodyIsRobotNotBackground) {
  absl::StatusOr<Scenario> sc = Scenario::Load("scenarios/baxter-table.yaml");
  ASSERT_TRUE(sc.ok()) << sc.status();
  int bodies = 0;
  for (const Solid& s : sc->background) bodies += s.robot_body;
  EXPECT_EQ(bodies, 4);  // pedestal, torso, head, parked left arm
  auto rig = PerceptionRig::Create(*sc);
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto sim = CellSimulator::Create(*sc);
  ASSERT_TRUE(sim.ok());
  bool fused = false;
  for (int k = 0; k < 10; ++k) {
    for (const sensors::SensorBundle& b : (*sim)->Step(1.0 / 15)) {
      auto up = (*rig)->Feed(b);
      ASSERT_TRUE(up.ok()) << up.status();
      fused = fused || up->has_value();
    }
  }
  ASSERT_TRUE(fused);
  const grid::WorkspaceGrid& spec = (*rig)->grid().spec();
  const std::vector<robot::Shape> fixed = sc->robot.PlanningShapes(true, true)[0];
  ASSERT_FALSE(fixed.empty());
  const double radius = 0.5 * std::sqrt(3.0) * spec.cell_m;
  int touching = 0;
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    for (const robot::Shape& f : fixed) {
      if (robot::DistanceToPoint(f, spec.Center(c)) > radius) continue;
      ++touching;
      EXPECT_EQ((*rig)->grid().label(c), perception::CellLabel::kRobot) << "cell " << c;
      break;
    }
  }
  EXPECT_GT(touching, 10);
  int torso = 0;
  for (std::uint32_t c : BackgroundCells(*sc, spec, 0.87, /*robot_body=*/true)) {
    ++torso;
    EXPECT_EQ((*rig)->grid().label(c), perception::CellLabel::kRobot) << "cell " << c;
  }
  EXPECT_GT(torso, 100);
}

}  // namespace
}  // namespace ilot::scenario
