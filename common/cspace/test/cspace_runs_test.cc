// The C-space run-length codec: round trips (random grids, fixed seed), edge cases, and every
// kind of malformed input refused with the grid left unchanged.
#include "ilot/cspace/cspace_runs.h"

#include <gtest/gtest.h>

#include <random>

namespace ilot::cspace {
namespace {

std::vector<uint32_t> Encode(const std::vector<uint8_t>& grid) {
  auto runs = EncodeRuns(grid);
  EXPECT_TRUE(runs.ok()) << runs.status();
  return runs.ok() ? *std::move(runs) : std::vector<uint32_t>{};
}

TEST(CSpaceRuns, RoundTripsRandomGrids) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 200; ++trial) {
    const size_t n = std::uniform_int_distribution<size_t>(1, 500)(rng);
    const double p = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    std::bernoulli_distribution bit(p);
    std::vector<uint8_t> grid(n);
    for (auto& b : grid) b = bit(rng) ? static_cast<uint8_t>(1 + rng() % 255) : 0;
    const std::vector<uint32_t> runs = Encode(grid);
    ASSERT_EQ(runs.size() % 2, 0U);
    // Maximal runs: sorted, non-empty, separated by at least one zero cell.
    for (size_t i = 0; i < runs.size(); i += 2) {
      ASSERT_GT(runs[i + 1], 0U);
      if (i > 0) {
        ASSERT_GT(runs[i], runs[i - 2] + runs[i - 1]);
      }
    }
    std::vector<uint8_t> back(n, 7);
    ASSERT_TRUE(DecodeRuns(runs, back).ok());
    for (size_t c = 0; c < n; ++c) ASSERT_EQ(back[c], grid[c] != 0 ? 1 : 0) << "cell " << c;
  }
}

TEST(CSpaceRuns, EmptyAllZeroAllOnesAndEdges) {
  EXPECT_TRUE(Encode({}).empty());
  EXPECT_TRUE(Encode({0, 0, 0}).empty());
  EXPECT_EQ(Encode({1, 1, 1, 1}), (std::vector<uint32_t>{0, 4}));
  EXPECT_EQ(Encode({1, 0, 0, 1}), (std::vector<uint32_t>{0, 1, 3, 1}));
  EXPECT_EQ(Encode({0, 2, 3, 0, 9}), (std::vector<uint32_t>{1, 2, 4, 1}));

  std::vector<uint8_t> grid(4, 1);
  ASSERT_TRUE(DecodeRuns({}, grid).ok());
  EXPECT_EQ(grid, (std::vector<uint8_t>{0, 0, 0, 0}));
  const std::vector<uint32_t> all = {0, 4};
  ASSERT_TRUE(DecodeRuns(all, grid).ok());
  EXPECT_EQ(grid, (std::vector<uint8_t>{1, 1, 1, 1}));
  const std::vector<uint32_t> edges = {0, 1, 3, 1};
  ASSERT_TRUE(DecodeRuns(edges, grid).ok());
  EXPECT_EQ(grid, (std::vector<uint8_t>{1, 0, 0, 1}));
  const std::vector<uint32_t> touching = {0, 2, 2, 1};  // not maximal, still well formed
  ASSERT_TRUE(DecodeRuns(touching, grid).ok());
  EXPECT_EQ(grid, (std::vector<uint8_t>{1, 1, 1, 0}));
  std::vector<uint8_t> none;
  EXPECT_TRUE(DecodeRuns({}, none).ok());
}

TEST(CSpaceRuns, RefusesMalformedRunsAndLeavesTheGridUnchanged) {
  const std::vector<uint8_t> before = {0, 1, 1, 0, 1, 0, 0, 0};
  const std::vector<std::pair<std::vector<uint32_t>, std::string>> bad = {
      {{1}, "pairs"},                 // odd count
      {{1, 0}, "empty"},              // empty run
      {{6, 3}, "past"},               // past the end
      {{8, 1}, "past"},               // starts at the end
      {{0, 9}, "past"},               // longer than the grid
      {{4294967295U, 2}, "past"},     // start + length overflows uint32
      {{4, 2, 1, 1}, "before"},       // unsorted
      {{1, 3, 2, 1}, "before"},       // overlapping
      {{0, 1, 0, 1}, "before"},       // repeated
      {{0, 1, 2, 1, 5, 0}, "empty"},  // a later bad run: nothing written
  };
  for (const auto& [runs, why] : bad) {
    std::vector<uint8_t> grid = before;
    const absl::Status st = DecodeRuns(runs, grid);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << why;
    EXPECT_NE(st.message().find(why), std::string::npos) << st.message();
    EXPECT_EQ(grid, before) << st.message();
  }
}

}  // namespace
}  // namespace ilot::cspace
