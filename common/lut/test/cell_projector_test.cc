#include "ilot/lut/cell_projector.h"

#include <gtest/gtest.h>

#include <random>

#include "ilot/lut/brute_force.h"

namespace ilot::lut {
namespace {

struct RobotCase {
  std::string path;
  bool with_tool;
};

const std::vector<RobotCase> kRobots = {{"robots/abb-irb910sc-2d.yaml", false},
                                        {"robots/abb-irb910sc-3d.yaml", true},
                                        {"robots/ur5e.yaml", true},
                                        {"robots/baxter-right.yaml", false},
                                        {"robots/baxter-right.yaml", true}};

robot::RobotModel Load(const RobotCase& c) {
  auto m = robot::RobotModel::Load(c.path);
  EXPECT_TRUE(m.ok()) << m.status();
  if (c.with_tool) {
    auto tool = robot::Part::Load("robots/tools/suction-gripper.yaml");
    EXPECT_TRUE(tool.ok()) << tool.status();
    EXPECT_TRUE(m->Attach(*tool).ok());
  }
  return *std::move(m);
}

// The closed-form per-joint solve equals exact distance sampled at every C-cell centre:
// conservative (never misses) and tight (adds nothing beyond a micrometre of slack).
TEST(CellProjector, LevelSolveMatchesSampling) {
  std::mt19937 rng(1234);
  for (const auto& rc : kRobots) {
    SCOPED_TRACE(rc.path);
    const auto robot = Load(rc);
    const auto grid = *robot.reference_grid();
    const CellProjector dut(robot, grid, {});
    for (int level = 0; level < robot.planning_dofs(); ++level) {
      std::uniform_real_distribution<> coord(-1.2, 1.2), rad(0.0, 0.05), unit(-1, 1),
          turn(-M_PI, M_PI);
      // Half the points anywhere, half near a body of this level (rotated about the joint axis).
      const auto& joint = robot.joints()[static_cast<size_t>(level)];
      std::vector<robot::Shape> near;
      const auto all_shapes = robot.PlanningShapes(true, true);
      for (const auto& s : all_shapes[static_cast<size_t>(level) + 1]) {
        near.push_back(s.Transformed(joint.FixedPart()));
      }
      int nonempty = 0;
      for (int t = 0; t < 4000; ++t) {
        Eigen::Vector3d p(coord(rng), coord(rng), 0.5 * coord(rng));
        if (t % 2 == 0 && !near.empty()) {
          const auto& s = near[static_cast<size_t>(t / 2) % near.size()];
          const double spread = s.BoundingRadius() + 0.08;
          p = s.BoundingCenter() + spread * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
          if (joint.type == robot::JointType::kRevolute) {
            p = Eigen::AngleAxisd(turn(rng), Eigen::Vector3d::UnitZ()) * p;
          } else {
            p.z() += std::uniform_real_distribution<>(joint.min, joint.max)(rng);
          }
        }
        const double r = rad(rng);
        const AxisMask fast = dut.SolveLevel(level, p, r);
        const AxisMask ref = dut.SolveLevelBySampling(level, p, r);
        const AxisMask loose = dut.SolveLevelBySampling(level, p, r + 1e-6);
        for (int i = 0; i < robot.axes()[level].cells; ++i) {
          ASSERT_FALSE(ref.Test(i) && !fast.Test(i))
              << "missed: level " << level << " cell " << i << " p=" << p.transpose() << " r=" << r;
          ASSERT_FALSE(fast.Test(i) && !loose.Test(i))
              << "extra: level " << level << " cell " << i << " p=" << p.transpose() << " r=" << r;
        }
        nonempty += ref.Any() ? 1 : 0;
      }
      EXPECT_GT(nonempty, 20) << "level " << level << ": test points never touch the bodies";
    }
  }
}

TEST(CellProjector, BaxterUsesClosedFormsOnly) {
  const auto robot = Load({"robots/baxter-right.yaml", true});
  const CellProjector dut(robot, *robot.reference_grid(), {});
  for (int level = 0; level < robot.planning_dofs(); ++level) {
    for (auto m : dut.Methods(level)) EXPECT_NE(m, CellProjector::Method::kSampled) << level;
  }
}

// Against the FCL brute force on random cells near the robot: nothing missing, and the share of
// false positives (LUT C-cells whose pose does not touch the cube) stays small.
TEST(CellProjector, ConservativeAndTightAgainstBruteForce) {
  std::mt19937 rng(99);
  for (const auto& rc : kRobots) {
    SCOPED_TRACE(rc.path);
    const auto robot = Load(rc);
    const auto grid = *robot.reference_grid();
    const CellProjector dut(robot, grid, {});
    const BruteForce ref(robot, grid, {});
    std::uniform_int_distribution<int64_t> pick(0, grid.Cells() - 1);
    Accuracy acc;
    int tested = 0;
    const int want = robot.CSpaceCells() > 100000 ? 12 : 40;
    for (int attempt = 0; attempt < 20000 && tested < want; ++attempt) {
      const int64_t cell = pick(rng);
      std::vector<lut::Run> runs;
      dut.Project(cell, runs);
      if (runs.empty() && attempt % 10 != 0) continue;  // mostly cells the robot can reach
      const auto truth = ref.Colliding(cell);
      Accuracy one;
      Compare(runs, truth, one);
      ASSERT_EQ(one.missing, 0u) << "cell " << cell << " misses " << one.missing << " C-cells";
      acc.lut_cells += one.lut_cells;
      acc.true_cells += one.true_cells;
      acc.false_positive += one.false_positive;
      ++tested;
    }
    EXPECT_GT(acc.true_cells, 0u);
    std::printf("%s%s: %d cells, LUT %llu C-cells, false positives %.2f %%\n", rc.path.c_str(),
                rc.with_tool ? " +tool" : "", tested,
                static_cast<unsigned long long>(acc.lut_cells), 100 * acc.FalsePositiveShare());
    EXPECT_LT(acc.FalsePositiveShare(), 0.10);
  }
}

TEST(CellProjector, RunsAreSortedMergedAndInRange) {
  const auto robot = Load({"robots/baxter-right.yaml", false});
  const auto grid = *robot.reference_grid();
  const CellProjector dut(robot, grid, {});
  std::mt19937 rng(5);
  std::uniform_int_distribution<int64_t> pick(0, grid.Cells() - 1);
  for (int t = 0; t < 300; ++t) {
    std::vector<lut::Run> runs;
    dut.Project(pick(rng), runs);
    for (size_t i = 0; i < runs.size(); ++i) {
      ASSERT_GT(runs[i].length, 0u);
      ASSERT_LE(runs[i].start + runs[i].length, dut.CSpaceCells());
      if (i > 0) {
        ASSERT_GT(runs[i].start, runs[i - 1].start + runs[i - 1].length);
      }
    }
  }
}

TEST(AxisMask, SetRangeAcrossWords) {
  AxisMask dut;
  dut.SetRange(60, 130);
  for (int i = 0; i < 256; ++i) EXPECT_EQ(dut.Test(i), i >= 60 && i <= 130) << i;
}

}  // namespace
}  // namespace ilot::lut
