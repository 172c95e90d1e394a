#include "ilot/edt/edt.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <vector>

namespace ilot::edt {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Flat index <-> coordinates, C order.
std::vector<int> Coords(const std::vector<int>& dims, int64_t flat) {
  std::vector<int> c(dims.size());
  for (int a = static_cast<int>(dims.size()) - 1; a >= 0; --a) {
    c[static_cast<size_t>(a)] = static_cast<int>(flat % dims[static_cast<size_t>(a)]);
    flat /= dims[static_cast<size_t>(a)];
  }
  return c;
}

// Squared weighted distance between two cells, in double, with minimum-image wrapping.
double Dist2(const GridShape& shape, const std::vector<int>& p, const std::vector<int>& q) {
  double s = 0.0;
  for (size_t a = 0; a < p.size(); ++a) {
    int d = std::abs(p[a] - q[a]);
    if (!shape.periodic.empty() && shape.periodic[a]) d = std::min(d, shape.dims[a] - d);
    const double w = shape.weights.empty() ? 1.0 : static_cast<double>(shape.weights[a]);
    s += w * w * d * d;
  }
  return s;
}

std::vector<double> BruteForce(const GridShape& shape, const std::vector<uint8_t>& obstacle) {
  const int64_t cells = shape.Cells();
  std::vector<std::vector<int>> obs;
  for (int64_t i = 0; i < cells; ++i) {
    if (obstacle[static_cast<size_t>(i)] != 0) obs.push_back(Coords(shape.dims, i));
  }
  std::vector<double> out(static_cast<size_t>(cells), std::numeric_limits<double>::infinity());
  for (int64_t i = 0; i < cells; ++i) {
    const auto c = Coords(shape.dims, i);
    for (const auto& o : obs)
      out[static_cast<size_t>(i)] = std::min(out[static_cast<size_t>(i)], Dist2(shape, c, o));
  }
  return out;
}

enum class Pattern { kPixels, kBoxes };

std::vector<uint8_t> RandomGrid(const GridShape& shape, Pattern pattern, double density,
                                std::mt19937& rng) {
  const int64_t cells = shape.Cells();
  std::vector<uint8_t> g(static_cast<size_t>(cells), 0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (pattern == Pattern::kPixels) {
    for (auto& v : g) v = u(rng) < density ? 1 : 0;
    return g;
  }
  // Axis-aligned boxes (runs of equal g for the segment algorithm), wrapping on periodic axes.
  const int boxes = 1 + static_cast<int>(density * 10);
  for (int b = 0; b < boxes; ++b) {
    std::vector<int> lo(shape.dims.size()), len(shape.dims.size());
    for (size_t a = 0; a < shape.dims.size(); ++a) {
      lo[a] = static_cast<int>(rng() % static_cast<unsigned>(shape.dims[a]));
      len[a] = 1 + static_cast<int>(rng() % static_cast<unsigned>(std::max(1, shape.dims[a] / 2)));
    }
    for (int64_t i = 0; i < cells; ++i) {
      const auto c = Coords(shape.dims, i);
      bool in = true;
      for (size_t a = 0; a < c.size() && in; ++a) {
        int d = c[a] - lo[a];
        if (d < 0) d += shape.dims[a];
        in = d < len[a];
      }
      if (in) g[static_cast<size_t>(i)] = 1;
    }
  }
  return g;
}

GridShape RandomShape(int rank, int max_cells, bool periodic, bool weighted, std::mt19937& rng) {
  GridShape s;
  const int side = std::max(1, static_cast<int>(std::pow(max_cells, 1.0 / rank)));
  for (int a = 0; a < rank; ++a)
    s.dims.push_back(1 + static_cast<int>(rng() % static_cast<unsigned>(side + 2)));
  if (periodic) {
    for (int a = 0; a < rank; ++a) s.periodic.push_back(rng() % 2 == 0);
  }
  if (weighted) {
    for (int a = 0; a < rank; ++a) s.weights.push_back(static_cast<float>(1 + rng() % 3));
  }
  return s;
}

std::string Describe(const GridShape& s) {
  std::string out = "dims";
  for (const int d : s.dims) out.append(" ").append(std::to_string(d));
  out += " periodic";
  for (const bool p : s.periodic) out += p ? " 1" : " 0";
  out += " weights";
  for (const float w : s.weights) out.append(" ").append(std::to_string(w));
  return out;
}

// The contract suite: every algorithm, with 1 and 2 threads.
class EdtContract : public ::testing::TestWithParam<std::tuple<Algorithm, int>> {
 protected:
  // adapt_to_load off: the 2-thread cases must run on 2 threads even on a busy machine.
  Options Opts() const { return {std::get<0>(GetParam()), std::get<1>(GetParam()), false}; }

  // Exact equality with brute force (integer weights); the nearest map points at an obstacle
  // exactly at that distance.
  void CheckExact(const GridShape& shape, const std::vector<uint8_t>& obstacle) const {
    const auto want = BruteForce(shape, obstacle);
    const auto cells = static_cast<size_t>(shape.Cells());
    std::vector<float> dut(cells, -1.0F);
    std::vector<int32_t> nearest(cells, -7);
    ASSERT_TRUE(SquaredDistance(shape, obstacle, dut, nearest, Opts()).ok());
    std::vector<float> no_nearest(cells, -1.0F);
    ASSERT_TRUE(SquaredDistance(shape, obstacle, no_nearest, {}, Opts()).ok());
    for (size_t i = 0; i < cells; ++i) {
      ASSERT_EQ(static_cast<double>(dut[i]), want[i]) << Describe(shape) << " cell " << i;
      ASSERT_EQ(no_nearest[i], dut[i]) << Describe(shape) << " cell " << i;
      if (std::isinf(want[i])) {
        ASSERT_EQ(nearest[i], -1) << Describe(shape) << " cell " << i;
        continue;
      }
      ASSERT_GE(nearest[i], 0);
      ASSERT_LT(static_cast<size_t>(nearest[i]), cells);
      ASSERT_NE(obstacle[static_cast<size_t>(nearest[i])], 0) << Describe(shape) << " cell " << i;
      ASSERT_EQ(
          Dist2(shape, Coords(shape.dims, static_cast<int64_t>(i)), Coords(shape.dims, nearest[i])),
          want[i])
          << Describe(shape) << " cell " << i;
    }
  }
};

TEST_P(EdtContract, MatchesBruteForce1To5D) {
  std::mt19937 rng(1234);
  const double densities[] = {0.002, 0.03, 0.2, 0.6, 0.97};
  for (int rank = 1; rank <= 5; ++rank) {
    for (const bool periodic : {false, true}) {
      for (const bool weighted : {false, true}) {
        for (const double density : densities) {
          for (const Pattern pattern : {Pattern::kPixels, Pattern::kBoxes}) {
            for (int rep = 0; rep < 2; ++rep) {
              const GridShape shape =
                  RandomShape(rank, rank == 1 ? 40 : 900, periodic, weighted, rng);
              const auto grid = RandomGrid(shape, pattern, density, rng);
              CheckExact(shape, grid);
              if (HasFatalFailure()) return;
            }
          }
        }
      }
    }
  }
}

TEST_P(EdtContract, PeriodicLinesOfEverySmallLength) {
  // 2-D, axis 1 periodic and the fastest, axis 0 periodic and strided: lengths 1..9 each.
  std::mt19937 rng(99);
  for (int n0 = 1; n0 <= 9; ++n0) {
    for (int n1 = 1; n1 <= 9; ++n1) {
      GridShape shape{.dims = {n0, n1}, .periodic = {true, true}, .weights = {}};
      for (const double density : {0.05, 0.3}) {
        auto grid = RandomGrid(shape, Pattern::kPixels, density, rng);
        grid[rng() % grid.size()] = 1;
        CheckExact(shape, grid);
        if (HasFatalFailure()) return;
      }
    }
  }
}

TEST_P(EdtContract, SingleObstacleGivesPeriodicDistance) {
  // One obstacle in a periodic ring of 36 cells (a revolute joint with a full turn).
  GridShape shape{.dims = {3, 36}, .periodic = {false, true}, .weights = {}};
  std::vector<uint8_t> grid(3 * 36, 0);
  grid[1 * 36 + 2] = 1;
  std::vector<float> dut(grid.size());
  ASSERT_TRUE(Distance(shape, grid, dut, {}, Opts()).ok());
  EXPECT_EQ(dut[1 * 36 + 35], 3.0F);  // 35 -> 0 -> 1 -> 2 wraps
  EXPECT_EQ(dut[1 * 36 + 20], 18.0F);
  EXPECT_EQ(dut[1 * 36 + 21], 17.0F);
  EXPECT_EQ(dut[0 * 36 + 35], std::sqrt(10.0F));
}

TEST_P(EdtContract, NonIntegerWeightsWithinFloatTolerance) {
  std::mt19937 rng(5);
  for (int rep = 0; rep < 20; ++rep) {
    GridShape shape = RandomShape(3, 600, true, false, rng);
    std::uniform_real_distribution<float> w(0.1F, 3.0F);
    for (int a = 0; a < 3; ++a) shape.weights.push_back(w(rng));
    const auto grid = RandomGrid(shape, rep % 2 ? Pattern::kBoxes : Pattern::kPixels, 0.1, rng);
    const auto want = BruteForce(shape, grid);
    std::vector<float> dut(grid.size());
    std::vector<int32_t> nearest(grid.size());
    ASSERT_TRUE(SquaredDistance(shape, grid, dut, nearest, Opts()).ok());
    for (size_t i = 0; i < grid.size(); ++i) {
      if (std::isinf(want[i])) {
        ASSERT_TRUE(std::isinf(dut[i]));
        continue;
      }
      ASSERT_NEAR(dut[i], want[i], 1e-5 * (1.0 + want[i])) << Describe(shape) << " cell " << i;
      const double via =
          Dist2(shape, Coords(shape.dims, static_cast<int64_t>(i)), Coords(shape.dims, nearest[i]));
      ASSERT_NEAR(via, want[i], 1e-5 * (1.0 + want[i])) << Describe(shape) << " cell " << i;
    }
  }
}

TEST_P(EdtContract, NoObstacleIsInfiniteEverywhere) {
  for (int rank = 1; rank <= kMaxDims; ++rank) {
    GridShape shape;
    for (int a = 0; a < rank; ++a) shape.dims.push_back(2 + a % 3);
    std::vector<uint8_t> grid(static_cast<size_t>(shape.Cells()), 0);
    std::vector<float> dut(grid.size(), 0.0F);
    std::vector<int32_t> nearest(grid.size(), 0);
    ASSERT_TRUE(SquaredDistance(shape, grid, dut, nearest, Opts()).ok());
    for (size_t i = 0; i < grid.size(); ++i) {
      EXPECT_EQ(dut[i], kInf);
      EXPECT_EQ(nearest[i], -1);
    }
  }
}

TEST_P(EdtContract, LongAxesUseEveryKernel) {
  // Axis 0 longer than the direct-kernel limits (kAuto switches to the envelope there, and
  // kDirect falls back to it beyond 1024 cells), with and without wrapping.
  std::mt19937 rng(77);
  for (const int n : {65, 300, 1100}) {
    for (const bool wrap : {false, true}) {
      GridShape shape{.dims = {n, 3}, .periodic = {wrap, false}, .weights = {}};
      for (const double density : {0.003, 0.1}) {
        auto grid = RandomGrid(shape, Pattern::kPixels, density, rng);
        grid[rng() % grid.size()] = 1;
        CheckExact(shape, grid);
        if (HasFatalFailure()) return;
      }
    }
  }
}

TEST_P(EdtContract, TwoDimensionalRowsOfEveryKind) {
  // 2-D grids (column scan, then the row pass): kAuto picks the direct kernel on dense rows,
  // segments on rows with long runs (boxes) and FH on rows of distinct values far from any
  // obstacle (one obstacle); rows that are not a multiple of the 16-cell block or shorter than
  // it, weights on both axes, a wrapping row axis, a full row of obstacles, rows without any.
  std::mt19937 rng(808);
  for (const std::vector<int>& dims :
       {std::vector<int>{23, 301}, std::vector<int>{40, 16}, std::vector<int>{7, 17},
        std::vector<int>{300, 24}, std::vector<int>{5, 9}}) {
    for (const bool wrap : {false, true}) {
      for (const bool weighted : {false, true}) {
        GridShape shape{.dims = dims,
                        .periodic = {false, wrap},
                        .weights = weighted ? std::vector<float>{2, 3} : std::vector<float>{}};
        CheckExact(shape, RandomGrid(shape, Pattern::kPixels, 0.3, rng));
        CheckExact(shape, RandomGrid(shape, Pattern::kBoxes, 0.5, rng));
        auto sparse = RandomGrid(shape, Pattern::kPixels, 0.0, rng);
        sparse[rng() % sparse.size()] = 1;
        CheckExact(shape, sparse);
        auto full_row = sparse;
        const auto mid = static_cast<std::ptrdiff_t>(dims[1]) * (dims[0] / 2);
        std::fill(full_row.begin() + mid, full_row.begin() + mid + dims[1], 1);
        CheckExact(shape, full_row);
        if (HasFatalFailure()) return;
      }
    }
  }
}

TEST_P(EdtContract, SixDimensions) {
  std::mt19937 rng(66);
  GridShape shape{.dims = {3, 4, 2, 5, 3, 4},
                  .periodic = {false, true, false, true, false, false},
                  .weights = {1, 2, 1, 1, 3, 1}};
  for (const double density : {0.01, 0.2}) {
    CheckExact(shape, RandomGrid(shape, Pattern::kPixels, density, rng));
    if (HasFatalFailure()) return;
  }
}

TEST_P(EdtContract, BaxterSizedGridMatchesSingleThreadFh) {
  // A 4-D C-space-like grid of the Baxter size; compare with the reference configuration
  // (FH, 1 thread) everywhere and with brute force on sampled cells.
  std::mt19937 rng(2024);
  GridShape shape{.dims = {20, 19, 36, 16}, .periodic = {false, false, true, false}, .weights = {}};
  const auto grid = RandomGrid(shape, Pattern::kBoxes, 0.3, rng);
  const auto cells = static_cast<size_t>(shape.Cells());
  std::vector<float> ref(cells);
  std::vector<float> dut(cells);
  std::vector<int32_t> nearest(cells);
  ASSERT_TRUE(SquaredDistance(shape, grid, ref, {}, {Algorithm::kFelzenszwalb, 1}).ok());
  ASSERT_TRUE(SquaredDistance(shape, grid, dut, nearest, Opts()).ok());
  EXPECT_EQ(dut, ref);
  std::vector<std::vector<int>> obs;
  for (size_t i = 0; i < cells; ++i) {
    if (grid[i] != 0) obs.push_back(Coords(shape.dims, static_cast<int64_t>(i)));
  }
  ASSERT_FALSE(obs.empty());
  for (int k = 0; k < 200; ++k) {
    const size_t i = rng() % cells;
    const auto c = Coords(shape.dims, static_cast<int64_t>(i));
    double best = std::numeric_limits<double>::infinity();
    for (const auto& o : obs) best = std::min(best, Dist2(shape, c, o));
    ASSERT_EQ(static_cast<double>(dut[i]), best) << "cell " << i;
    ASSERT_EQ(Dist2(shape, c, Coords(shape.dims, nearest[i])), best);
  }
}

TEST_P(EdtContract, AdaptiveDistanceEqualsSeparateMapsAndFusion) {
  std::mt19937 rng(31);
  GridShape shape{.dims = {9, 7, 12, 5}, .periodic = {false, false, true, false}, .weights = {}};
  const auto obstacle = RandomGrid(shape, Pattern::kBoxes, 0.2, rng);
  auto human = RandomGrid(shape, Pattern::kPixels, 0.0, rng);
  human[100] = human[101] = human[1700] = 1;
  const auto cells = obstacle.size();
  std::vector<float> d(cells), dh(cells), fused(cells);
  std::vector<int32_t> n(cells), nh(cells);
  ASSERT_TRUE(Distance(shape, obstacle, d, n, Opts()).ok());
  ASSERT_TRUE(Distance(shape, human, dh, nh, Opts()).ok());
  ASSERT_TRUE(FuseHuman(d, dh, 1.5F, fused).ok());
  std::vector<float> ad(cells), adh(cells), aad(cells);
  std::vector<int32_t> an(cells), anh(cells);
  AdaptiveMaps dut{ad, adh, aad, an, anh};
  ASSERT_TRUE(AdaptiveDistance(shape, obstacle, human, 1.5F, dut, Opts()).ok());
  EXPECT_EQ(ad, d);
  EXPECT_EQ(adh, dh);
  EXPECT_EQ(aad, fused);
  EXPECT_EQ(an, n);
  EXPECT_EQ(anh, nh);
  // Without nearest maps, and with no human at all: D_adapt = D.
  std::vector<uint8_t> nobody(cells, 0);
  ASSERT_TRUE(AdaptiveDistance(shape, obstacle, nobody, 3.0F, {ad, adh, aad, {}, {}}, Opts()).ok());
  EXPECT_EQ(aad, d);
  EXPECT_EQ(adh[0], kInf);
}

INSTANTIATE_TEST_SUITE_P(AllAlgorithms, EdtContract,
                         ::testing::Combine(::testing::Values(Algorithm::kFelzenszwalb,
                                                              Algorithm::kSegments,
                                                              Algorithm::kAuto, Algorithm::kDirect),
                                            ::testing::Values(1, 2)),
                         [](const auto& param_info) {
                           const Algorithm a = std::get<0>(param_info.param);
                           const std::string name = a == Algorithm::kFelzenszwalb ? "Fh"
                                                    : a == Algorithm::kSegments   ? "Segments"
                                                    : a == Algorithm::kDirect     ? "Direct"
                                                                                  : "Auto";
                           return name + std::to_string(std::get<1>(param_info.param)) + "Threads";
                         });

TEST(EdtTest, DistanceIsSqrtOfSquaredDistance) {
  std::mt19937 rng(8);
  GridShape shape{.dims = {13, 17, 6}, .periodic = {}, .weights = {1.0F, 0.5F, 2.0F}};
  const auto grid = RandomGrid(shape, Pattern::kPixels, 0.05, rng);
  std::vector<float> d2(grid.size()), dut(grid.size());
  ASSERT_TRUE(SquaredDistance(shape, grid, d2, {}).ok());
  ASSERT_TRUE(Distance(shape, grid, dut, {}).ok());
  for (size_t i = 0; i < grid.size(); ++i) EXPECT_EQ(dut[i], std::sqrt(d2[i]));
}

TEST(EdtTest, RejectsInvalidShapes) {
  std::vector<uint8_t> g(8, 1);
  std::vector<float> d(8);
  std::vector<int32_t> n(8);
  const auto code = [&](const GridShape& s, std::span<float> out, std::span<int32_t> near) {
    return SquaredDistance(s, g, out, near).code();
  };
  const auto kBad = absl::StatusCode::kInvalidArgument;
  EXPECT_EQ(code(GridShape{}, d, n), kBad);                               // rank 0
  EXPECT_EQ(code(GridShape{.dims = {1, 1, 1, 1, 1, 1, 8}}, d, n), kBad);  // rank 7
  EXPECT_EQ(code(GridShape{.dims = {8, 0}}, d, n), kBad);                 // empty axis
  EXPECT_EQ(code(GridShape{.dims = {-2, -4}}, d, n), kBad);               // negative
  EXPECT_EQ(code(GridShape{.dims = {3, 3}}, d, n), kBad);                 // 9 != 8 cells
  EXPECT_EQ(code(GridShape{.dims = {2, 4}}, std::span<float>(d).first(7), n), kBad);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}}, d, std::span<int32_t>(n).first(3)), kBad);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}, .periodic = {true}}, d, n), kBad);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}, .weights = {1.0F}}, d, n), kBad);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}, .weights = {1.0F, 0.0F}}, d, n), kBad);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}, .weights = {-1.0F, 1.0F}}, d, n), kBad);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}, .weights = {1.0F, kInf}}, d, n), kBad);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}}, d, n), absl::StatusCode::kOk);
  EXPECT_EQ(code(GridShape{.dims = {2, 4}}, d, {}), absl::StatusCode::kOk);
  EXPECT_EQ(Distance(GridShape{.dims = {9}}, g, d, {}).code(), kBad);
}

TEST(EdtTest, FuseHumanTakesTheMinimumAndChecksArguments) {
  const std::vector<float> dist = {0.0F, 1.0F, 4.0F, 9.0F, kInf};
  const std::vector<float> human = {6.0F, 0.0F, 6.0F, kInf, 3.0F};
  std::vector<float> dut(5);
  ASSERT_TRUE(FuseHuman(dist, human, 3.0F, dut).ok());
  EXPECT_EQ(dut, (std::vector<float>{0.0F, 0.0F, 2.0F, 9.0F, 1.0F}));
  ASSERT_TRUE(FuseHuman(dist, human, 1.0F, dut).ok());
  EXPECT_EQ(dut, (std::vector<float>{0.0F, 0.0F, 4.0F, 9.0F, 3.0F}));
  EXPECT_FALSE(FuseHuman(dist, human, 0.5F, dut).ok());
  EXPECT_FALSE(FuseHuman(dist, human, std::nanf(""), dut).ok());
  EXPECT_FALSE(FuseHuman(dist, std::span<const float>(human).first(4), 1.0F, dut).ok());
}

TEST(EdtTest, ResolveAlgorithmPicksDirectForShortAxesOnly) {
  EXPECT_EQ(ResolveAlgorithm(36), Algorithm::kDirect);
  EXPECT_EQ(ResolveAlgorithm(GridShape{.dims = {20, 19, 36, 16}}), Algorithm::kDirect);
  EXPECT_NE(ResolveAlgorithm(4096), Algorithm::kDirect);
}

TEST(EdtTest, ResolveAlgorithmNeverReturnsAuto) {
  EXPECT_NE(ResolveAlgorithm(GridShape{.dims = {20, 19, 36, 16}}), Algorithm::kAuto);
  EXPECT_NE(ResolveAlgorithm(GridShape{.dims = {512, 512}}), Algorithm::kAuto);
}

}  // namespace
}  // namespace ilot::edt
