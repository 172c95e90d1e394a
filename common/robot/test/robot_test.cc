#include <gtest/gtest.h>
#include <mrpt/kinematics/CKinematicChain.h>
#include <mrpt/poses/CPose3D.h>

#include <filesystem>
#include <numbers>
#include <random>

#include "ilot/robot/robot_model.h"
#include "ilot/robot/robot_yaml.h"

namespace ilot::robot {
namespace {

const std::vector<std::string> kRobots = {"robots/baxter-right.yaml", "robots/abb-irb910sc-2d.yaml",
                                          "robots/abb-irb910sc-3d.yaml", "robots/ur5e.yaml"};

RobotModel LoadOrDie(const std::string& path) {
  auto m = RobotModel::Load(path);
  EXPECT_TRUE(m.ok()) << m.status();
  return *std::move(m);
}

std::vector<double> RandomConfig(const RobotModel& m, std::mt19937& rng) {
  std::vector<double> q;
  for (const Joint& j : m.joints())
    q.push_back(std::uniform_real_distribution<>(j.min, j.max)(rng));
  return q;
}

TEST(RobotModel, ShippedRobotsLoad) {
  for (const auto& path : kRobots) {
    SCOPED_TRACE(path);
    const RobotModel dut = LoadOrDie(path);
    EXPECT_GT(dut.CSpaceCells(), 0);
    EXPECT_TRUE(dut.reference_grid().has_value());
  }
}

TEST(RobotModel, BaxterCSpaceMatchesThesis) {
  const RobotModel dut = LoadOrDie("robots/baxter-right.yaml");
  EXPECT_EQ(dut.CSpaceDims(), (std::vector<int>{20, 19, 36, 16}));
  EXPECT_EQ(dut.CSpaceCells(), 218880);
  EXPECT_TRUE(dut.axes()[2].periodic);
  EXPECT_EQ(dut.reference_grid()->Cells(), 400221);
}

// Forward kinematics cross-checked against MRPT's CKinematicChain (independent DH code).
TEST(RobotModel, ForwardKinematicsMatchesMrpt) {
  std::mt19937 rng(42);
  for (const auto& path : kRobots) {
    SCOPED_TRACE(path);
    const RobotModel dut = LoadOrDie(path);
    for (int trial = 0; trial < 200; ++trial) {
      const auto q = RandomConfig(dut, rng);
      mrpt::kinematics::CKinematicChain chain;
      for (size_t k = 0; k < dut.joints().size(); ++k) {
        const Joint& j = dut.joints()[k];
        const bool prismatic = j.type == JointType::kPrismatic;
        chain.addLink(prismatic ? j.theta : j.theta + q[k], prismatic ? j.d + q[k] : j.d, j.r,
                      j.alpha, prismatic);
      }
      std::vector<mrpt::poses::CPose3D> poses;
      chain.recomputeAllPoses(poses);
      const auto X = dut.Forward(q);
      ASSERT_EQ(poses.size(), X.size());
      for (size_t k = 0; k < X.size(); ++k) {
        const auto H = poses[k].getHomogeneousMatrixVal<mrpt::math::CMatrixDouble44>();
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 4; ++c) {
            EXPECT_NEAR(X[k].matrix()(r, c), H(r, c), 1e-9) << "frame " << k;
          }
        }
      }
    }
  }
}

// In envelope mode every real wrist body stays inside the envelope bodies for every pose.
TEST(RobotModel, EnvelopesEncloseTheWrist) {
  std::mt19937 rng(7);
  for (const auto& path : kRobots) {
    SCOPED_TRACE(path);
    RobotModel dut = LoadOrDie(path);
    auto tool = Part::Load("robots/tools/suction-gripper.yaml");
    ASSERT_TRUE(tool.ok()) << tool.status();
    ASSERT_TRUE(dut.Attach(*tool).ok());
    const int n = dut.planning_dofs();
    for (int trial = 0; trial < 2000; ++trial) {
      const auto q = RandomConfig(dut, rng);
      const auto X = dut.Forward(q);
      std::vector<Shape> envelopes;
      for (const Body& b : dut.bodies()) {
        if (!b.envelope) continue;
        for (const Shape& s : b.shapes) envelopes.push_back(s.Transformed(X[b.frame]));
      }
      for (const Body& b : dut.bodies()) {
        if (b.envelope || b.frame <= n) continue;
        for (const Shape& s0 : b.shapes) {
          const Shape s = s0.Transformed(X[b.frame]);
          bool inside = false;
          for (const Shape& e : envelopes) {
            if (e.type != ShapeType::kSphere && e.type != ShapeType::kCylinder) continue;
            if (e.type == ShapeType::kSphere &&
                (s.BoundingCenter() - e.a).norm() + s.BoundingRadius() <= e.radius + 1e-9) {
              inside = true;
            }
            if (e.type == ShapeType::kCylinder) {
              // Both bounding-sphere ends of the body inside the cylinder shrunk by its radius.
              const double r = s.BoundingRadius();
              const Eigen::Vector3d c = s.BoundingCenter();
              const Eigen::Vector3d u = (e.b - e.a).normalized();
              const double t = (c - e.a).dot(u);
              const double radial = (c - e.a - t * u).norm();
              if (radial + r <= e.radius + 1e-9 && t - r >= -1e-9 &&
                  t + r <= (e.b - e.a).norm() + 1e-9) {
                inside = true;
              }
            }
          }
          EXPECT_TRUE(inside) << b.name << " leaves every envelope";
          if (!inside) return;
        }
      }
    }
  }
}

TEST(RobotModel, CanonicalTextIgnoresCommentsButNotGeometry) {
  const std::string base = R"(name: r
joints: [{name: a, type: revolute, r: 0.3, min_deg: -90, max_deg: 90}]
cspace: {joints: [a], step: [10]}
bodies: [{name: l, frame: 1, shapes: [{type: sphere, center: [0, 0, 0], radius: 0.05}]}]
)";
  auto a = RobotModel::Parse(base, "a.yaml");
  auto b = RobotModel::Parse("# a comment\n" + base, "b.yaml");
  std::string changed = base;
  changed.replace(changed.find("0.05"), 4, "0.06");
  auto c = RobotModel::Parse(changed, "c.yaml");
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->CanonicalText(), b->CanonicalText());
  EXPECT_NE(a->CanonicalText(), c->CanonicalText());
}

struct BadCase {
  std::string what;
  std::string yaml;
  std::string expect;  // substring of the error
};

TEST(RobotModel, BadFilesGiveClearErrors) {
  const std::string joints =
      "joints: [{name: a, type: revolute, r: 0.3, min_deg: -90, max_deg: 90}]\n";
  const std::string cspace = "cspace: {joints: [a], step: [10]}\n";
  const std::string body =
      "bodies: [{name: l, frame: 1, shapes: [{type: sphere, center: [0, 0, 0], radius: 0.05}]}]\n";
  const std::vector<BadCase> cases = {
      {"unknown shape",
       "name: r\n" + joints + cspace +
           "bodies: [{name: l, frame: 1, shapes: [{type: cone, center: [0, 0, 0], radius: 1}]}]\n",
       "bad.yaml:4:46: bodies[0].shapes[0].type: unknown shape 'cone'"},
      {"negative radius",
       "name: r\n" + joints + cspace +
           "bodies: [{name: l, frame: 1, shapes: [{type: sphere, center: [0, 0, 0], radius: "
           "-0.1}]}]\n",
       "negative radius"},
      {"min > max",
       "name: r\njoints: [{name: a, type: revolute, min_deg: 90, max_deg: -90}]\n" + cspace + body,
       "joints[0]: limits min > max"},
      {"resolution 0", "name: r\n" + joints + "cspace: {joints: [a], step: [0]}\n" + body,
       "cspace.step[0]: resolution must be > 0"},
      {"too large",
       "name: r\n"
       "joints: [{name: a, min_deg: -180, max_deg: 180}, {name: b, min_deg: -180, max_deg: 180},"
       " {name: c, min_deg: -180, max_deg: 180}, {name: d, min_deg: -180, max_deg: 180}]\n"
       "cspace: {joints: [a, b, c, d], step: [1.5, 1.5, 1.5, 1.5]}\n" +
           body,
       "C-space too large for memory"},
      {"missing field",
       "name: r\n" + joints + cspace +
           "bodies: [{name: l, frame: 1, shapes: [{type: sphere, radius: 1}]}]\n",
       "bodies[0].shapes[0].center: required field is missing"},
      {"bad frame",
       "name: r\n" + joints + cspace +
           "bodies: [{name: l, frame: 5, shapes: [{type: sphere, center: [0,0,0], radius: 1}]}]\n",
       "bodies[0].frame: frame must be an integer in 0..1"},
      {"yaml syntax", "name: r\njoints: [\n", "YAML syntax error"},
      {"not first joints",
       "name: r\n"
       "joints: [{name: a, min_deg: -90, max_deg: 90}, {name: b, min_deg: -90, max_deg: 90}]\n"
       "cspace: {joints: [b], step: [10]}\n" +
           body,
       "C-space joints must be the first joints"},
      // Unknown keys and values of the wrong kind: file:line:column, never an exception.
      {"typo at the top", "name: r\n" + joints + cspace + body + "refrence_grid: {}\n",
       "bad.yaml:5:1: robot.refrence_grid: unknown field"},
      {"typo in a joint",
       "name: r\njoints: [{name: a, min_dg: -90, max_deg: 90}]\n" + cspace + body,
       "bad.yaml:2:20: joints[0].min_dg: unknown field"},
      {"list as a C-space joint name",
       "name: r\n" + joints + "cspace: {joints: [[a]], step: [10]}\n" + body,
       "bad.yaml:3:19: cspace.joints[0]: expected a name"},
      {"string as an envelope flag",
       "name: r\n" + joints + cspace +
           "bodies: [{name: l, frame: 1, envelope: maybe, shapes: [{type: sphere, center: [0, 0, "
           "0], radius: 0.05}]}]\n",
       "bad.yaml:4:40: bodies[0].envelope: expected true or false"},
      {"list as a wrist value",
       "name: r\njoints: [{name: a, min_deg: -90, max_deg: 90}, {name: b, min_deg: -90, max_deg: "
       "90}]\n" +
           cspace + "wrist: {mode: fixed, fixed: {b: [1]}}\n" + body,
       "bad.yaml:4:33: wrist.fixed.b: expected a number"},
      {"sequence as a map key",
       "name: r\njoints: [{name: a, min_deg: -90, max_deg: 90}, {name: b, min_deg: -90, max_deg: "
       "90}]\n" +
           cspace + "wrist: {mode: fixed, fixed: {[b]: 1}}\n" + body,
       "bad.yaml:4:30: wrist.fixed: expected a name"},
      {"fractional grid dims",
       "name: r\n" + joints + cspace + body +
           "reference_grid: {origin: [0, 0, 0], cell: 0.05, dims: [4, 4.5, 4]}\n",
       "reference_grid.dims[1]: expected an integer"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    auto dut = RobotModel::Parse(c.yaml, "bad.yaml");
    ASSERT_FALSE(dut.ok());
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(dut.status().message().find(c.expect), std::string::npos) << dut.status().message();
    EXPECT_NE(dut.status().message().find("bad.yaml"), std::string::npos);
  }
  EXPECT_EQ(RobotModel::Load("robots/does-not-exist.yaml").status().code(),
            absl::StatusCode::kNotFound);
}

// Physical ranges (robots/README.md "Limits"): sizes, coordinates, joint limits and C-space
// steps beyond them are refused at load. Before, `half: [1e308, ...]` aborted FCL (doSimplex2),
// limits of +-1e300 deg never finished a LUT and a step of 1e-300 collapsed an axis to 1 cell.
TEST(RobotModel, PhysicalRangesAreCheckedAtLoad) {
  const std::string joints =
      "joints: [{name: a, type: revolute, r: 0.3, min_deg: -90, max_deg: 90}]\n";
  const std::string cspace = "cspace: {joints: [a], step: [10]}\n";
  auto body = [](const std::string& shape) {
    return "bodies: [{name: l, frame: 1, shapes: [" + shape + "]}]\n";
  };
  const std::string sphere = body("{type: sphere, center: [0, 0, 0], radius: 0.05}");
  const std::vector<BadCase> cases = {
      {"huge box",
       "name: r\n" + joints + cspace +
           body("{type: box, center: [0, 0, 0], half: [1e308, 0.1, 0.1]}"),
       "bodies[0].shapes[0].half[0]: 1e+308 m is outside [0.0001, 100] m"},
      {"far sphere",
       "name: r\n" + joints + cspace + body("{type: sphere, center: [0, 0, 1e9], radius: 0.05}"),
       "bodies[0].shapes[0].center[2]: 1e+09 m is outside [-100, 100] m"},
      {"huge radius",
       "name: r\n" + joints + cspace +
           body("{type: capsule, a: [0, 0, 0], b: [0, 0, 1], radius: 1e200}"),
       "bodies[0].shapes[0].radius: 1e+200 m is outside"},
      {"tiny radius",
       "name: r\n" + joints + cspace + body("{type: sphere, center: [0, 0, 0], radius: 1e-300}"),
       "bodies[0].shapes[0].radius: 1e-300 m is outside [0.0001, 100] m"},
      {"huge limits",
       "name: r\njoints: [{name: a, min_deg: -1e300, max_deg: 1e300}]\n" + cspace + sphere,
       "joints[0].min_deg: -1e+300 deg is outside [-720, 720] deg"},
      {"huge prismatic",
       "name: r\njoints: [{name: a, type: prismatic, min: 0, max: 1e6}]\n"
       "cspace: {joints: [a], step: [0.01]}\n" +
           sphere,
       "joints[0].max: 1e+06 m is outside [-10, 10] m"},
      {"huge DH length",
       "name: r\njoints: [{name: a, d: 1e30, min_deg: -90, max_deg: 90}]\n" + cspace + sphere,
       "joints[0].d: 1e+30 m is outside"},
      {"tiny step",
       "name: r\njoints: [{name: a, min_deg: -140, max_deg: 140}]\n"
       "cspace: {joints: [a], step: [1e-300]}\n" +
           sphere,
       "cspace.step[0]: step 1e-300 deg is outside [0.01, 360] deg"},
      {"step too fine for the axis",
       "name: r\njoints: [{name: a, min_deg: -140, max_deg: 140}]\n"
       "cspace: {joints: [a], step: [0.02]}\n" +
           sphere,
       "cspace.step[0]: 1.4e+04 cells on a: at most 256 per axis"},
      {"tiny grid cell",
       "name: r\n" + joints + cspace + sphere +
           "reference_grid: {origin: [0, 0, 0], cell: 1e-9, dims: [4, 4, 4]}\n",
       "reference_grid.cell: 1e-09 m is outside [0.001, 1] m"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    auto dut = RobotModel::Parse(c.yaml, "bad.yaml");
    ASSERT_FALSE(dut.ok());
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(dut.status().message().find(c.expect), std::string::npos) << dut.status().message();
  }
  // The grid library's own check (--grid flags, lut-job requests) has the same cell range.
  EXPECT_FALSE(grid::ParseGrid("0,0,0,1e-9,4,4,4").ok());
  EXPECT_FALSE(grid::ParseGrid("0,0,1e9,0.05,4,4,4").ok());
  EXPECT_TRUE(grid::ParseGrid("0,0,0,0.001,4,4,4").ok());
}

TEST(RobotYaml, SectionsReadOnTheirOwn) {
  const std::string text =
      "joints: [{name: a, min_deg: -180, max_deg: 180}, {name: s, type: prismatic, min: 0, "
      "max: 0.2}]\n"
      "cspace: {joints: [a], step: [10], periodic: [a]}\n";
  auto read = [&](auto section) {
    using T = typename std::decay_t<decltype(section(
        std::declval<const util::YamlReader&>(), std::declval<const YAML::Node&>()))>::value_type;
    return util::ReadYaml<T>(text, "s.yaml", section);
  };
  auto joints = read([](const util::YamlReader& rd, const YAML::Node& root) {
    return yaml::ReadJoints(rd, root);
  });
  ASSERT_TRUE(joints.ok()) << joints.status();
  ASSERT_EQ(joints->size(), 2u);
  EXPECT_EQ((*joints)[1].type, JointType::kPrismatic);
  EXPECT_DOUBLE_EQ((*joints)[0].min, -std::numbers::pi);
  auto axes = read([&](const util::YamlReader& rd, const YAML::Node& root) {
    return yaml::ReadCSpace(rd, root, *joints);
  });
  ASSERT_TRUE(axes.ok()) << axes.status();
  ASSERT_EQ(axes->size(), 1u);
  EXPECT_TRUE((*axes)[0].periodic);
  EXPECT_EQ((*axes)[0].cells, 36);
  auto wrist = read([&](const util::YamlReader& rd, const YAML::Node& root) {
    return yaml::ReadWrist(rd, root, *joints, 1);
  });
  ASSERT_TRUE(wrist.ok()) << wrist.status();
  EXPECT_EQ(wrist->mode, WristMode::kEnvelope);
  EXPECT_EQ(wrist->center_frame, 1);
  EXPECT_EQ(wrist->rest, (std::vector<double>{0.0, 0.0}));
  auto none = read([](const util::YamlReader& rd, const YAML::Node& root) {
    return yaml::ReadReferenceGrid(rd, root);
  });
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
}

TEST(Shapes, PointDistances) {
  const Shape cyl = Shape::Cylinder({0, 0, 0}, {0, 0, 1}, 0.5);
  EXPECT_DOUBLE_EQ(DistanceToPoint(cyl, {0, 0, 0.5}), 0.0);
  EXPECT_DOUBLE_EQ(DistanceToPoint(cyl, {1.5, 0, 0.5}), 1.0);
  EXPECT_NEAR(DistanceToPoint(cyl, {1.5, 0, 2}), std::hypot(1.0, 1.0), 1e-12);
  const Shape cap = Shape::Capsule({0, 0, 0}, {0, 0, 1}, 0.5);
  EXPECT_NEAR(DistanceToPoint(cap, {0, 0, 2}), 0.5, 1e-12);
  const Shape box =
      Shape::Box({1, 0, 0}, {0.5, 0.5, 0.5},
                 Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix());
  EXPECT_NEAR(DistanceToPoint(box, {1 + std::sqrt(2.0), 0, 0}), std::sqrt(2.0) - std::sqrt(0.5),
              1e-12);
}

}  // namespace
}  // namespace ilot::robot

#include "ilot/robot/inverse_kinematics.h"

namespace ilot::robot {
namespace {

// IK(FK(q)) reaches the same tool point for random reachable configurations of every robot, and
// an unreachable target is reported, not approximated.
TEST(InverseKinematics, RecoversRandomToolPoints) {
  std::mt19937 rng(11);
  for (const auto& path : kRobots) {
    SCOPED_TRACE(path);
    const RobotModel robot = LoadOrDie(path);
    for (int t = 0; t < 10; ++t) {
      std::vector<double> q;
      for (int i = 0; i < robot.planning_dofs(); ++i) {
        const Joint& j = robot.joints()[static_cast<size_t>(i)];
        q.push_back(std::uniform_real_distribution<>(j.min, j.max)(rng));
      }
      const Eigen::Vector3d target = ToolPoint(robot, q);
      auto dut = SolvePositionIk(robot, target);
      ASSERT_TRUE(dut.ok()) << dut.status();
      EXPECT_LT((ToolPoint(robot, *dut) - target).norm(), 1e-4);
      for (int i = 0; i < robot.planning_dofs(); ++i) {
        EXPECT_GE((*dut)[static_cast<size_t>(i)], robot.joints()[static_cast<size_t>(i)].min);
        EXPECT_LE((*dut)[static_cast<size_t>(i)], robot.joints()[static_cast<size_t>(i)].max);
      }
    }
    EXPECT_EQ(SolvePositionIk(robot, {5, 5, 5}).status().code(), absl::StatusCode::kNotFound);
  }
}

}  // namespace
}  // namespace ilot::robot
