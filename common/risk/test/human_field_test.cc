#include "ilot/risk/human_field.h"

#include <gtest/gtest.h>

#include <random>

namespace ilot::risk {
namespace {

// Distance from p to the axis-aligned cube of cell c.
double BoxDistance(const grid::WorkspaceGrid& g, int64_t c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d =
      ((p - g.Center(c)).cwiseAbs() - Eigen::Vector3d::Constant(g.cell_m / 2)).cwiseMax(0.0);
  return d.norm();
}

TEST(HumanField, ConservativeAgainstBruteForce) {
  const grid::WorkspaceGrid g{{-0.5, -0.4, -0.3}, 0.05, {20, 16, 12}};
  std::mt19937 rng(3);
  std::uniform_int_distribution<uint32_t> cell(0, static_cast<uint32_t>(g.Cells() - 1));
  std::uniform_real_distribution<double> x(-0.8, 0.8);
  HumanField field(g);
  for (int round = 0; round < 5; ++round) {
    std::vector<uint32_t> cells;
    std::vector<uint8_t> labels;
    for (int i = 0; i < 8; ++i) {
      cells.push_back(cell(rng));
      labels.push_back(i % 3 == 0 ? 3 : 4);  // background or human
    }
    ASSERT_TRUE(field.Apply(cells, labels, round % 2 == 0).ok());
    std::vector<int64_t> human;
    for (int64_t c = 0; c < g.Cells(); ++c) {
      if (std::find(field.cells().begin(), field.cells().end(), c) != field.cells().end()) {
        human.push_back(c);
      }
    }
    ASSERT_FALSE(human.empty());
    for (int q = 0; q < 200; ++q) {
      const Eigen::Vector3d p(x(rng), x(rng), x(rng));
      double truth = 1e9;
      for (int64_t c : human) truth = std::min(truth, BoxDistance(g, c, p));
      const HumanField::Nearest n = field.Query(p);
      ASSERT_TRUE(n.any);
      EXPECT_LE(n.distance_m, truth + 1e-9) << p.transpose();
      // Not needlessly pessimistic: within two cell diagonals (+ the distance outside the grid).
      const Eigen::Vector3d lo = g.origin_0,
                            hi = g.origin_0 + g.cell_m * Eigen::Vector3d(20, 16, 12);
      const double outside = (p.cwiseMax(lo).cwiseMin(hi) - p).norm();
      EXPECT_GE(n.distance_m, truth - 2 * std::sqrt(3.0) * g.cell_m - 2 * outside - 1e-9);
    }
  }
}

TEST(HumanField, LabelsLeaveAndSnapshotsReplace) {
  const grid::WorkspaceGrid g{{0, 0, 0}, 0.1, {10, 10, 10}};
  HumanField field(g);
  EXPECT_FALSE(field.Query({0.5, 0.5, 0.5}).any);
  EXPECT_TRUE(std::isinf(field.Query({0.5, 0.5, 0.5}).distance_m));
  const uint32_t a = static_cast<uint32_t>(g.Flat(1, 1, 1)),
                 b = static_cast<uint32_t>(g.Flat(8, 8, 8));
  const uint32_t cells[] = {a, b};
  const uint8_t human[] = {4, 4};
  ASSERT_TRUE(field.Apply(cells, human, false).ok());
  EXPECT_EQ(field.human_cells(), 2);
  const uint8_t freed[] = {1};
  ASSERT_TRUE(field.Apply(std::span(cells, 1), freed, false).ok());
  EXPECT_EQ(field.human_cells(), 1);
  EXPECT_EQ(field.cells()[0], b);
  EXPECT_NEAR(field.Query(g.Center(b)).distance_m, 0.0, 1e-12);
  ASSERT_TRUE(field.Apply(std::span(cells, 1), std::span(human, 1), true).ok());
  EXPECT_EQ(field.human_cells(), 1);
  EXPECT_EQ(field.cells()[0], a);
}

TEST(HumanField, RejectsBadDeltasWholly) {
  const grid::WorkspaceGrid g{{0, 0, 0}, 0.1, {4, 4, 4}};
  HumanField field(g);
  const uint32_t cells[] = {1, 64};
  const uint8_t labels[] = {4, 4};
  EXPECT_FALSE(field.Apply(cells, labels, false).ok());
  EXPECT_EQ(field.human_cells(), 0);
  const uint8_t bad[] = {4, 9};
  const uint32_t ok_cells[] = {1, 2};
  EXPECT_NE(field.Apply(ok_cells, bad, false).message().find("labels[1]"), std::string::npos);
  EXPECT_FALSE(field.Apply(ok_cells, std::span(labels, 1), false).ok());
}

}  // namespace
}  // namespace ilot::risk
