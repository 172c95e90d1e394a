#include <cstdint>
#include <iostream>
#include <random>
#include <vector>

#include "brute_force_edt.h"
#include "gtest/gtest.h"
#include "ilot/skeleton/delta_medial_axis.h"
#include "ilot/skeleton/grid_topology.h"

namespace ilot::skeleton {
namespace {

using testing::AddRandomBoxes;
using testing::BruteForceEdt;
using testing::Maps;

GridTopology Topo(std::vector<int> dims, std::vector<bool> periodic = {}) {
  auto t = GridTopology::Create(std::move(dims), std::move(periodic));
  EXPECT_TRUE(t.ok()) << t.status();
  return *t;
}

// rows x cols grid with full obstacle rows at `wall_rows`.
std::vector<uint8_t> Rows(const GridTopology& t, std::vector<int> wall_rows) {
  std::vector<uint8_t> occ(t.Cells(), 0);
  for (int r : wall_rows) {
    for (int c = 0; c < t.Dim(1); ++c) occ[t.Index({r, c})] = 1;
  }
  return occ;
}

std::vector<uint8_t> SkeletonOf(const GridTopology& t, const std::vector<uint8_t>& occ,
                                SkeletonOptions opt) {
  const Maps m = BruteForceEdt(t, occ);
  auto dut = DeltaMedialAxis::Create(t, m.distance, m.nearest, opt);
  EXPECT_TRUE(dut.ok()) << dut.status();
  return dut->ComputeAll();
}

TEST(GridTopologyTest, StepsWrapOnlyOnPeriodicAxes) {
  const GridTopology dut = Topo({4, 5}, {false, true});
  EXPECT_EQ(dut.Cells(), 20);
  EXPECT_EQ(dut.Step(dut.Index({0, 4}), 1, +1), dut.Index({0, 0}));
  EXPECT_EQ(dut.Step(dut.Index({0, 0}), 1, -1), dut.Index({0, 4}));
  EXPECT_EQ(dut.Step(dut.Index({3, 2}), 0, +1), -1);
  EXPECT_EQ(dut.Step(dut.Index({0, 2}), 0, -1), -1);
  const Coord d = dut.Displacement({0, 4}, {3, 0});
  EXPECT_EQ(d[0], 3);
  EXPECT_EQ(d[1], 1);
  EXPECT_DOUBLE_EQ(dut.Distance(dut.Index({0, 4}), dut.Index({0, 0})), 1.0);
  const Coord c = dut.Coords(dut.Index({2, 3}));
  EXPECT_EQ(c[0], 2);
  EXPECT_EQ(c[1], 3);
}

TEST(GridTopologyDeathTest, CoordsOfACellOutsideTheGridAborts) {
  const GridTopology dut = Topo({4, 5}, {false, true});
  EXPECT_DEATH((void)dut.Coords(-1), "GridTopology::Coords: cell outside the grid");
  EXPECT_DEATH((void)dut.Coords(dut.Cells()), "GridTopology::Coords: cell outside the grid");
}

TEST(DeltaMedialAxisDeathTest, IsSkeletonOfACellOutsideTheGridAborts) {
  const GridTopology t = Topo({6, 7});
  const Maps m = BruteForceEdt(t, Rows(t, {0, 5}));
  auto dut = DeltaMedialAxis::Create(t, m.distance, m.nearest, {.delta = 1.0});
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_DEATH((void)dut->IsSkeleton(-1), "IsSkeleton: cell outside the grid");
  EXPECT_DEATH((void)dut->IsSkeleton(t.Cells()), "IsSkeleton: cell outside the grid");
  EXPECT_EQ(dut->evaluations(), 0);  // the refused calls evaluated nothing in this process
}

TEST(GridTopologyTest, RejectsBadShapes) {
  EXPECT_FALSE(GridTopology::Create({}).ok());
  EXPECT_FALSE(GridTopology::Create({2, 2, 2, 2, 2, 2, 2}).ok());
  EXPECT_FALSE(GridTopology::Create({3, 0}).ok());
  EXPECT_FALSE(GridTopology::Create({3, 3}, {true}).ok());
  EXPECT_FALSE(GridTopology::Create({3, 3}, {}, {1.0F, 0.0F}).ok());
}

TEST(DeltaMedialAxisTest, OddCorridorGivesItsCentreLine) {
  const GridTopology t = Topo({13, 40});
  const auto sk = SkeletonOf(t, Rows(t, {0, 12}), {.delta = 2.0});
  for (int r = 0; r < 13; ++r) {
    for (int c = 0; c < 40; ++c) {
      EXPECT_EQ(sk[t.Index({r, c})], r == 6 ? 1 : 0) << r << "," << c;
    }
  }
}

TEST(DeltaMedialAxisTest, EvenCorridorKeepsBothTiedRows) {
  const GridTopology t = Topo({12, 30});
  const auto sk = SkeletonOf(t, Rows(t, {0, 11}), {.delta = 2.0});
  for (int r = 0; r < 12; ++r) {
    for (int c = 0; c < 30; ++c) {
      EXPECT_EQ(sk[t.Index({r, c})], (r == 5 || r == 6) ? 1 : 0) << r << "," << c;
    }
  }
}

TEST(DeltaMedialAxisTest, DeltaFiltersNarrowPassages) {
  const GridTopology t = Topo({7, 20});  // free rows 1..5, centre clearance 3
  const auto occ = Rows(t, {0, 6});
  int64_t on_wide = 0;
  for (const uint8_t v : SkeletonOf(t, occ, {.delta = 2.5})) on_wide += v;
  EXPECT_EQ(on_wide, 20);
  for (const uint8_t v : SkeletonOf(t, occ, {.delta = 3.0})) EXPECT_EQ(v, 0);
}

TEST(DeltaMedialAxisTest, PeriodicAxisSeesTheWayRound) {
  // Obstacle columns 0 and 1 on a 30-column ring: the far side (columns 15, 16) is the axis.
  const GridTopology ring = Topo({6, 30}, {false, true});
  std::vector<uint8_t> occ(ring.Cells(), 0);
  for (int r = 0; r < 6; ++r) occ[ring.Index({r, 0})] = occ[ring.Index({r, 1})] = 1;
  const auto sk = SkeletonOf(ring, occ, {.delta = 2.0});
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 30; ++c) {
      EXPECT_EQ(sk[ring.Index({r, c})], (c == 15 || c == 16) ? 1 : 0) << r << "," << c;
    }
  }
  const GridTopology flat = Topo({6, 30});
  for (const uint8_t v : SkeletonOf(flat, occ, {.delta = 2.0})) EXPECT_EQ(v, 0);
}

TEST(DeltaMedialAxisTest, SampledSegmentRejectsChordsThroughLowClearance) {
  // Hand-made maps: x = (2,10) and x' = (2,11) project far apart along row 0, whose D is 0.
  const GridTopology t = Topo({5, 20});
  std::vector<float> d(t.Cells(), 1.0F);
  std::vector<int32_t> p(t.Cells(), static_cast<int32_t>(t.Index({0, 0})));
  for (int c = 0; c < 20; ++c) d[t.Index({0, c})] = 0.0F;
  const int64_t x = t.Index({2, 10});
  d[x] = 5.0F;
  d[t.Index({2, 11})] = 4.0F;
  p[x] = static_cast<int32_t>(t.Index({0, 2}));
  p[t.Index({2, 11})] = static_cast<int32_t>(t.Index({0, 18}));
  auto sampled = DeltaMedialAxis::Create(t, d, p, {.delta = 2.0});
  auto length =
      DeltaMedialAxis::Create(t, d, p, {.delta = 2.0, .segment_test = SegmentTest::kLength});
  ASSERT_TRUE(sampled.ok() && length.ok());
  EXPECT_FALSE(sampled->Evaluate(x));
  EXPECT_TRUE(length->Evaluate(x));
  d[t.Index({0, 13})] = 3.0F;  // one clear point on the chord is enough
  auto clear = DeltaMedialAxis::Create(t, d, p, {.delta = 2.0});
  ASSERT_TRUE(clear.ok());
  EXPECT_TRUE(clear->Evaluate(x));
}

class RandomScenes : public ::testing::TestWithParam<std::vector<int>> {};

TEST_P(RandomScenes, OnDemandMatchesFullGridAndSampledIsSubsetOfLength) {
  const std::vector<int> dims = GetParam();
  std::vector<bool> periodic(dims.size(), false);
  periodic.back() = true;
  const GridTopology t = Topo(dims, periodic);
  std::mt19937_64 rng(42 + dims.size());
  std::vector<uint8_t> occ(t.Cells(), 0);
  AddRandomBoxes(t, 6, 2, rng, occ);
  const Maps m = BruteForceEdt(t, occ);
  auto dut = DeltaMedialAxis::Create(t, m.distance, m.nearest, {.delta = 1.5});
  auto len = DeltaMedialAxis::Create(t, m.distance, m.nearest,
                                     {.delta = 1.5, .segment_test = SegmentTest::kLength});
  ASSERT_TRUE(dut.ok() && len.ok());
  const auto full = dut->ComputeAll();
  const auto full_len = len->ComputeAll();
  int64_t on = 0, on_len = 0;
  for (int64_t i = 0; i < t.Cells(); ++i) {
    const int64_t c = (i * 7919) % t.Cells();  // scattered query order
    ASSERT_EQ(dut->IsSkeleton(c), full[c] != 0) << c;
    if (full[c]) {
      EXPECT_LE(full_len[c], full[c]);
      EXPECT_GT(m.distance[c], 1.5F);
    }
    on += full[c];
    on_len += full_len[c];
  }
  EXPECT_GT(on, 0);
  EXPECT_LE(on, on_len);
  EXPECT_EQ(dut->evaluations(), t.Cells());
  EXPECT_TRUE(dut->IsSkeleton(0) == (full[0] != 0));
  EXPECT_EQ(dut->evaluations(), t.Cells());  // memo hit
}

INSTANTIATE_TEST_SUITE_P(Dims, RandomScenes,
                         ::testing::Values(std::vector<int>{40, 37}, std::vector<int>{14, 15, 16},
                                           std::vector<int>{8, 9, 10, 7}));

class Incremental : public ::testing::TestWithParam<SegmentTest> {};

TEST_P(Incremental, UpdateDropsOnlyStaleEntriesAndStaysExact) {
  const GridTopology t = Topo({60, 60}, {false, true});
  std::mt19937_64 rng(7);
  std::vector<uint8_t> occ(t.Cells(), 0);
  AddRandomBoxes(t, 12, 3, rng, occ);
  const Maps m0 = BruteForceEdt(t, occ);
  auto dut = DeltaMedialAxis::Create(t, m0.distance, m0.nearest,
                                     {.delta = 2.0, .segment_test = GetParam()});
  ASSERT_TRUE(dut.ok());
  for (int64_t c = 0; c < t.Cells(); ++c) dut->IsSkeleton(c);
  // A small obstacle appears (a hand in the scene).
  for (int r = 10; r < 13; ++r) {
    for (int c = 40; c < 43; ++c) occ[t.Index({r, c})] = 1;
  }
  const Maps m1 = BruteForceEdt(t, occ);
  auto stats = dut->Update(m1.distance, m1.nearest);
  ASSERT_TRUE(stats.ok()) << stats.status();
  std::cout << "update: changed=" << stats->changed_cells << " flipped=" << stats->flipped_cells
            << " invalidated=" << stats->invalidated << " retained=" << stats->retained << "\n";
  EXPECT_GT(stats->changed_cells, 0);
  EXPECT_GT(stats->invalidated, 0);
  EXPECT_GT(stats->retained, t.Cells() / 2);
  EXPECT_EQ(stats->invalidated + stats->retained, t.Cells());
  dut->ResetCounters();
  auto fresh = DeltaMedialAxis::Create(t, m1.distance, m1.nearest,
                                       {.delta = 2.0, .segment_test = GetParam()});
  ASSERT_TRUE(fresh.ok());
  const auto ref = fresh->ComputeAll();
  for (int64_t c = 0; c < t.Cells(); ++c) ASSERT_EQ(dut->IsSkeleton(c), ref[c] != 0) << c;
  EXPECT_EQ(dut->evaluations(), stats->invalidated);
}

INSTANTIATE_TEST_SUITE_P(Tests, Incremental,
                         ::testing::Values(SegmentTest::kSampled, SegmentTest::kLength));

TEST(TestEdtTest, SeparableMatchesBruteForce) {
  for (const bool periodic : {false, true}) {
    const GridTopology t = Topo({11, 13, 9}, {false, periodic, periodic});
    std::mt19937_64 rng(3);
    std::vector<uint8_t> occ(t.Cells(), 0);
    AddRandomBoxes(t, 4, 1, rng, occ);
    const Maps bf = BruteForceEdt(t, occ);
    const Maps dut = testing::SeparableEdt(t, occ);
    for (int64_t c = 0; c < t.Cells(); ++c) {
      ASSERT_NEAR(dut.distance[c], bf.distance[c], 1e-4) << c << " periodic " << periodic;
      ASSERT_GE(dut.nearest[c], 0);
      EXPECT_TRUE(occ[dut.nearest[c]]);
      EXPECT_NEAR(t.Distance(c, dut.nearest[c]), dut.distance[c], 1e-4);
    }
  }
}

TEST(DeltaMedialAxisTest, RejectsBadInput) {
  const GridTopology t = Topo({4, 4});
  std::vector<float> d(16, 1.0F);
  std::vector<int32_t> p(16, 0);
  EXPECT_FALSE(DeltaMedialAxis::Create(t, d, p, {.delta = -1.0}).ok());
  EXPECT_FALSE(DeltaMedialAxis::Create(t, std::vector<float>(15, 1.0F), p).ok());
  p[3] = 16;
  EXPECT_FALSE(DeltaMedialAxis::Create(t, d, p).ok());
  p[3] = 0;
  auto dut = DeltaMedialAxis::Create(t, d, p);
  ASSERT_TRUE(dut.ok());
  EXPECT_FALSE(dut->Update(std::vector<float>(3, 1.0F), p).ok());
}

}  // namespace
}  // namespace ilot::skeleton
