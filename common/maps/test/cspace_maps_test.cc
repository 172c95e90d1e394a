// The C-space maps shared by the replanner and the offline pipeline: sizing and joint-limit
// walls, D / D_human / D_adapt from C-grids, densification bounds, nearest clear cell.
#include "ilot/maps/cspace_maps.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace ilot::maps {
namespace {

robot::RobotModel Scara() {
  auto m = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  EXPECT_TRUE(m.ok()) << m.status();
  return *std::move(m);
}

TEST(CSpaceMaps, EmptyMapsHaveTheRobotsGridAndJointLimitWalls) {
  const robot::RobotModel robot = Scara();
  const auto dut = EmptyMaps(robot);
  ASSERT_TRUE(dut.ok()) << dut.status();
  const auto& t = dut->grid.topology;
  ASSERT_EQ(t.Rank(), 2);
  EXPECT_EQ(t.Dim(0), robot.axes()[0].cells);
  EXPECT_EQ(t.Dim(1), robot.axes()[1].cells);
  const auto n = static_cast<size_t>(t.Cells());
  ASSERT_EQ(dut->walls.size(), n);
  for (int64_t c = 0; c < t.Cells(); ++c) {
    const auto k = t.Coords(c);
    const bool border = k[0] == 0 || k[0] == t.Dim(0) - 1 || k[1] == 0 || k[1] == t.Dim(1) - 1;
    ASSERT_EQ(dut->walls[static_cast<size_t>(c)] != 0, border) << c;
    ASSERT_TRUE(std::isinf(dut->grid.distance[static_cast<size_t>(c)]));
  }
  EXPECT_EQ(Periods(robot), (std::vector<double>{0.0, 0.0}));  // both SCARA axes have limits
}

TEST(CSpaceMaps, UpdateMapsComputesDAdaptAndRefusesWrongSizes) {
  auto maps = EmptyMaps(Scara());
  ASSERT_TRUE(maps.ok());
  const auto& t = maps->grid.topology;
  const size_t n = static_cast<size_t>(t.Cells());
  std::vector<uint8_t> obstacle(n, 0), human(n, 0);
  const int64_t o = t.Index({40, 40}), h = t.Index({100, 100});
  obstacle[static_cast<size_t>(o)] = 1;
  human[static_cast<size_t>(h)] = 1;
  const float k_h = 2.0F;
  ASSERT_TRUE(UpdateMaps(obstacle, human, k_h, *maps).ok());
  EXPECT_EQ(maps->grid.occupancy[static_cast<size_t>(o)], 1);
  EXPECT_EQ(maps->grid.occupancy[static_cast<size_t>(h)], 1);
  EXPECT_EQ(maps->grid.occupancy[static_cast<size_t>(t.Index({0, 0}))], 0);  // walls: D only
  EXPECT_EQ(maps->grid.distance[static_cast<size_t>(o)], 0.0F);
  EXPECT_EQ(maps->grid.distance[static_cast<size_t>(h)], 0.0F);
  // Next to the human cell, D_adapt = min(D, D_human / k_h) = 1 / k_h.
  const auto beside = static_cast<size_t>(t.Index({100, 101}));
  EXPECT_FLOAT_EQ(maps->dist_human[beside], 1.0F);
  EXPECT_FLOAT_EQ(maps->grid.distance[beside], 1.0F / k_h);
  EXPECT_EQ(maps->grid.nearest[beside], h);
  // A wall is at distance 0 in D (not an occupied cell).
  EXPECT_EQ(maps->dist_obstacle[static_cast<size_t>(t.Index({0, 5}))], 0.0F);

  std::vector<uint8_t> short_grid(n - 1, 0);
  EXPECT_EQ(UpdateMaps(short_grid, human, k_h, *maps).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(UpdateMaps(obstacle, short_grid, k_h, *maps).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(CSpaceMaps, DensifyBoundsEveryStepAndTakesTheShortWayOnPeriodicAxes) {
  planning::CSpaceGrid g;
  g.topology = *planning::GridTopology::Create({10, 36}, {false, true});
  g.resolution = {0.1, 2 * std::numbers::pi / 36};
  const trajectory::Path path = {Eigen::Vector2d(0.0, 3.0), Eigen::Vector2d(0.55, -3.0)};
  const trajectory::Path dut = Densify(g, path, 0.5);
  ASSERT_GE(dut.size(), 3U);
  EXPECT_TRUE(dut.front().isApprox(path.front()));
  double max_step0 = 0, max_step1 = 0;
  for (size_t i = 1; i < dut.size(); ++i) {
    max_step0 = std::max(max_step0, std::abs(dut[i][0] - dut[i - 1][0]) / g.resolution[0]);
    max_step1 = std::max(max_step1, std::abs(dut[i][1] - dut[i - 1][1]) / g.resolution[1]);
  }
  EXPECT_LE(max_step0, 0.5 + 1e-9);
  EXPECT_LE(max_step1, 0.5 + 1e-9);
  // 3 -> -3 rad the short way round (through pi): the last point is 2 pi - 6 rad past 3.
  EXPECT_NEAR(dut.back()[1], 3.0 + (2 * std::numbers::pi - 6.0), 1e-9);
  EXPECT_NEAR(dut.back()[0], 0.55, 1e-9);
}

TEST(CSpaceMaps, NearestClearCell) {
  auto maps = EmptyMaps(Scara());
  ASSERT_TRUE(maps.ok());
  const auto& t = maps->grid.topology;
  const size_t n = static_cast<size_t>(t.Cells());
  std::vector<uint8_t> obstacle(n, 0), human(n, 0);
  const int64_t o = t.Index({40, 40});
  obstacle[static_cast<size_t>(o)] = 1;
  ASSERT_TRUE(UpdateMaps(obstacle, human, 1.5F, *maps).ok());
  const int64_t far = t.Index({70, 70});
  EXPECT_EQ(NearestClearCell(maps->grid, far, 3.0), far);
  const int64_t clear = NearestClearCell(maps->grid, o, 3.0);
  ASSERT_GE(clear, 0);
  EXPECT_GT(maps->grid.distance[static_cast<size_t>(clear)], 3.0F);
  EXPECT_LE(t.Distance(o, clear), 4.0);  // the first ring past D = 3
  EXPECT_EQ(NearestClearCell(maps->grid, -1, 3.0), -1);
  EXPECT_EQ(NearestClearCell(maps->grid, t.Cells(), 3.0), -1);
  EXPECT_EQ(NearestClearCell(maps->grid, far, std::numeric_limits<double>::infinity()), -1);
}

}  // namespace
}  // namespace ilot::maps
