#include <chrono>
#include <cmath>
#include <deque>
#include <iostream>
#include <limits>
#include <queue>
#include <random>
#include <vector>

#include "brute_force_edt.h"
#include "gtest/gtest.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/planning/ompl_planners.h"
#include "ilot/planning/planner.h"

namespace ilot::planning {
namespace {

using skeleton::DeltaMedialAxis;
using skeleton::testing::AddRandomBoxes;
using skeleton::testing::FillBox;
using skeleton::testing::SeparableEdt;

GridTopology Topo(std::vector<int> dims, std::vector<bool> periodic = {}) {
  auto t = GridTopology::Create(std::move(dims), std::move(periodic));
  EXPECT_TRUE(t.ok()) << t.status();
  return *t;
}

CSpaceGrid MakeGrid(const GridTopology& t, std::vector<uint8_t> occ) {
  const auto m = SeparableEdt(t, occ);
  CSpaceGrid g{
      .topology = t, .occupancy = std::move(occ), .distance = m.distance, .nearest = m.nearest};
  return g;
}

// A room with a solid block in the middle: two ways round (corridors of width 9).
CSpaceGrid BlockRoom() {
  const GridTopology t = Topo({31, 61});
  std::vector<uint8_t> occ(t.Cells(), 0);
  FillBox(t, occ, {0, 0}, {30, 0});
  FillBox(t, occ, {0, 60}, {30, 60});
  FillBox(t, occ, {0, 0}, {0, 60});
  FillBox(t, occ, {30, 0}, {30, 60});
  FillBox(t, occ, {10, 10}, {20, 50});
  return MakeGrid(t, occ);
}

bool Connected(const GridTopology& t, const std::vector<int64_t>& cells, Connectivity conn) {
  for (size_t i = 0; i + 1 < cells.size(); ++i) {
    const auto nb = Neighbours(t, cells[i], conn);
    if (std::find(nb.begin(), nb.end(), cells[i + 1]) == nb.end()) return false;
  }
  return true;
}

bool Contains(const std::vector<int64_t>& v, int64_t c) {
  return std::find(v.begin(), v.end(), c) != v.end();
}

// Checks every documented property of a successful grid path.
void ExpectValidPath(const CSpaceGrid& g, const PlanRequest& req, const PlanResult& r, double delta,
                     Connectivity conn) {
  ASSERT_EQ(r.status, PlanStatus::kSuccess) << r.detail;
  ASSERT_FALSE(r.cells.empty());
  EXPECT_EQ(r.cells.front(), req.start);
  EXPECT_EQ(r.cells.back(), req.goal);
  EXPECT_TRUE(Connected(g.topology, r.cells, conn));
  ASSERT_EQ(r.joints.size(), r.cells.size());
  for (const int64_t c : r.cells) {
    EXPECT_EQ(g.occupancy[c], 0);
    if (!Contains(r.start_ascent, c) && !Contains(r.goal_ascent, c)) {
      EXPECT_GT(g.distance[c], delta) << "cell " << c << " off the ascent chains";
    }
  }
  EXPECT_GT(r.min_clearance, 0.0);
  EXPECT_GE(r.cumulative_clearance, r.min_clearance);
  EXPECT_GT(r.length, 0.0);
}

// Independent reference: ascent as documented, then Dijkstra over the FULL-grid skeleton.
std::vector<int64_t> RefAscent(const CSpaceGrid& g, const std::vector<uint8_t>& target,
                               int64_t start) {
  std::vector<int64_t> chain{start};
  int64_t cur = start;
  while (!target[cur]) {
    int64_t best = -1;
    float bd = -1.0F;
    for (int a = 0; a < g.topology.Rank(); ++a) {
      for (int dir = -1; dir <= 1; dir += 2) {
        const int64_t nb = g.topology.Step(cur, a, dir);
        if (nb < 0 || g.distance[nb] <= bd || Contains(chain, nb)) continue;
        best = nb;
        bd = g.distance[nb];
      }
    }
    if (best < 0 || bd < g.distance[cur] || chain.size() > 1000) return {};
    chain.push_back(best);
    cur = best;
  }
  return chain;
}

double RefDijkstra(const CSpaceGrid& g, std::vector<uint8_t> admit, int64_t s, int64_t goal,
                   Connectivity conn) {
  const auto& t = g.topology;
  std::vector<double> dist(t.Cells(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int64_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
  dist[s] = 0.0;
  pq.push({0.0, s});
  while (!pq.empty()) {
    auto [d, c] = pq.top();
    pq.pop();
    if (d > dist[c]) continue;
    if (c == goal) return d;
    for (const int64_t nb : Neighbours(t, c, conn)) {
      if (!admit[nb]) continue;
      const double nd = d + t.Distance(c, nb);
      if (nd < dist[nb] - 1e-12) {
        dist[nb] = nd;
        pq.push({nd, nb});
      }
    }
  }
  return -1.0;
}

TEST(SkeletonAStarTest, BlockRoomPathStaysOnTheSkeleton) {
  const CSpaceGrid g = BlockRoom();
  SkeletonAStar dut({.skeleton = {.delta = 2.0}});
  const PlanRequest req{.start = g.topology.Index({3, 3}), .goal = g.topology.Index({27, 57})};
  const PlanResult r = dut.Plan(g, req);
  ExpectValidPath(g, req, r, 2.0, Connectivity::kFull);
  EXPECT_EQ(r.start_ascent.front(), req.start);
  EXPECT_EQ(r.goal_ascent.front(), req.goal);
  EXPECT_TRUE(dut.skeleton()->IsSkeleton(r.start_ascent.back()));
  EXPECT_TRUE(dut.skeleton()->IsSkeleton(r.goal_ascent.back()));
  EXPECT_GT(r.skeleton_evaluations, 0);
  EXPECT_LT(r.skeleton_evaluations, g.topology.Cells());
  EXPECT_TRUE(dut.last_rebuilt());
}

TEST(SkeletonAStarTest, AxisConnectivityGivesAxisSteps) {
  const CSpaceGrid g = BlockRoom();
  SkeletonAStar dut({.skeleton = {.delta = 2.0}, .connectivity = Connectivity::kAxis});
  const PlanRequest req{.start = g.topology.Index({3, 3}), .goal = g.topology.Index({27, 57})};
  ExpectValidPath(g, req, dut.Plan(g, req), 2.0, Connectivity::kAxis);
}

struct Scene {
  std::vector<int> dims;
  std::vector<bool> periodic;
  int boxes;
  int half;
};

class Completeness : public ::testing::TestWithParam<Scene> {};

TEST_P(Completeness, FindsAPathIffTheFullSkeletonHasOneAndItIsShortest) {
  const Scene sc = GetParam();
  const GridTopology t = Topo(sc.dims, sc.periodic);
  std::mt19937_64 rng(1234 + sc.dims.size());
  std::vector<uint8_t> occ(t.Cells(), 0);
  AddRandomBoxes(t, sc.boxes, sc.half, rng, occ);
  const CSpaceGrid g = MakeGrid(t, occ);
  const double delta = 1.5;
  auto full_dma = DeltaMedialAxis::Create(t, g.distance, g.nearest, {.delta = delta});
  ASSERT_TRUE(full_dma.ok());
  const std::vector<uint8_t> full = full_dma->ComputeAll();
  SkeletonAStar dut({.skeleton = {.delta = delta}});
  std::vector<int64_t> free_cells;
  for (int64_t c = 0; c < t.Cells(); ++c) {
    if (!occ[c]) free_cells.push_back(c);
  }
  int found = 0, not_found = 0;
  for (int trial = 0; trial < 25; ++trial) {
    const PlanRequest req{.start = free_cells[rng() % free_cells.size()],
                          .goal = free_cells[rng() % free_cells.size()]};
    const PlanResult r = dut.Plan(g, req);
    const auto cs = RefAscent(g, full, req.start);
    const auto cg = RefAscent(g, full, req.goal);
    double ref = -1.0;
    if (!cs.empty() && !cg.empty()) {
      std::vector<uint8_t> admit = full;
      for (const int64_t c : cs) admit[c] = 1;
      for (const int64_t c : cg) admit[c] = 1;
      ref = req.start == req.goal ? 0.0
                                  : RefDijkstra(g, admit, req.start, req.goal, Connectivity::kFull);
    }
    if (ref < 0.0) {
      EXPECT_EQ(r.status, PlanStatus::kGoalUnreachable) << "trial " << trial;
      EXPECT_FALSE(r.detail.empty());
      ++not_found;
    } else {
      ExpectValidPath(g, req, r, delta, Connectivity::kFull);
      EXPECT_NEAR(r.length, ref, 1e-6) << "trial " << trial;
      ++found;
    }
    EXPECT_FALSE(dut.last_rebuilt() && trial > 0);  // same maps: memo reused
  }
  std::cout << "found " << found << ", unreachable " << not_found << "\n";
  EXPECT_GT(found, 0);
}

INSTANTIATE_TEST_SUITE_P(Grids, Completeness,
                         ::testing::Values(Scene{{40, 45}, {false, false}, 10, 3},
                                           Scene{{16, 17, 18}, {false, true, false}, 8, 2},
                                           Scene{
                                               {10, 9, 12, 8}, {false, false, true, false}, 6, 1}));

TEST(BaselineTest, SkeletonKeepsMoreClearanceThanInflatedAStarInCorridors) {
  // An L-shaped corridor 11 cells wide, and a 3-D room with pillars.
  std::vector<CSpaceGrid> scenes;
  std::vector<PlanRequest> reqs;
  {
    const GridTopology t = Topo({50, 50});
    std::vector<uint8_t> occ(t.Cells(), 1);
    FillBox(t, occ, {2, 2}, {12, 47}, 0);
    FillBox(t, occ, {2, 37}, {47, 47}, 0);
    scenes.push_back(MakeGrid(t, occ));
    reqs.push_back({.start = t.Index({7, 4}), .goal = t.Index({45, 42})});
  }
  scenes.push_back(BlockRoom());
  reqs.push_back({.start = scenes.back().topology.Index({5, 5}),
                  .goal = scenes.back().topology.Index({25, 55})});
  {
    // Joint limits marked as obstacles: a border wall all round.
    const GridTopology t = Topo({20, 30, 20});
    std::vector<uint8_t> occ(t.Cells(), 1);
    FillBox(t, occ, {1, 1, 1}, {18, 28, 18}, 0);
    FillBox(t, occ, {0, 8, 0}, {13, 10, 19});
    FillBox(t, occ, {6, 18, 0}, {19, 20, 19});
    scenes.push_back(MakeGrid(t, occ));
    reqs.push_back({.start = t.Index({2, 2, 10}), .goal = t.Index({18, 27, 10})});
  }
  for (size_t i = 0; i < scenes.size(); ++i) {
    SkeletonAStar sk({.skeleton = {.delta = 2.0}});
    InflatedAStar inf({.skeleton = {.delta = 2.0}});
    const PlanResult a = sk.Plan(scenes[i], reqs[i]);
    const PlanResult b = inf.Plan(scenes[i], reqs[i]);
    ExpectValidPath(scenes[i], reqs[i], a, 2.0, Connectivity::kFull);
    ExpectValidPath(scenes[i], reqs[i], b, 2.0, Connectivity::kFull);
    std::cout << "scene " << i << ": skeleton D_cumul " << a.cumulative_clearance << " len "
              << a.length << "; inflated D_cumul " << b.cumulative_clearance << " len " << b.length
              << "\n";
    EXPECT_GE(a.cumulative_clearance, b.cumulative_clearance) << "scene " << i;
    EXPECT_LE(b.length, a.length + 1e-9) << "inflated A* is the shortest admitted path";
  }
}

// Brute-force travel-time cost of a polyline (every joint at up to lambda sqrt(min(D, floor)):
// time = largest joint displacement / speed), sampled far finer than the implementation, and
// its min D.
std::pair<double, double> TimeCostAndMin(const CSpaceGrid& g, const std::vector<CellPoint>& pts,
                                         double floor) {
  double cost = 0.0, min_d = g.DistanceAt(pts[0]);
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    double disp[kMaxDims] = {};
    g.topology.Displacement(pts[i].data(), pts[i + 1].data(), disp);
    double joint_span = 0.0;
    for (int a = 0; a < g.topology.Rank(); ++a)
      joint_span = std::max(joint_span, std::abs(disp[a]));
    const int n = std::max(1, static_cast<int>(std::ceil(joint_span / 0.02)));
    for (int k = 1; k <= n; ++k) {
      CellPoint p{};
      for (int a = 0; a < g.topology.Rank(); ++a) p[a] = pts[i][a] + disp[a] * k / n;
      const double d = g.DistanceAt(p);
      min_d = std::min(min_d, d);
      cost += joint_span / n / std::sqrt(std::clamp(d, 1e-6, floor));
    }
  }
  return {cost, min_d};
}

// Brute-force min D over every cell whose closed box [c - 0.5, c + 0.5] meets the polyline
// (slab test over the segment's bounding box): a superset of the cells any traversal visits.
double ClosedBoxMin(const CSpaceGrid& g, const std::vector<CellPoint>& pts) {
  const GridTopology& t = g.topology;
  const int rank = t.Rank();
  double min_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    double disp[kMaxDims] = {};
    t.Displacement(pts[i].data(), pts[i + 1].data(), disp);
    Coord lo{}, hi{};
    for (int a = 0; a < rank; ++a) {
      lo[a] = static_cast<int>(std::floor(std::min(pts[i][a], pts[i][a] + disp[a]))) - 1;
      hi[a] = static_cast<int>(std::ceil(std::max(pts[i][a], pts[i][a] + disp[a]))) + 1;
    }
    Coord c = lo;
    while (true) {
      double t0 = 0.0, t1 = 1.0;
      for (int a = 0; a < rank && t0 <= t1; ++a) {
        const double b0 = c[a] - 0.5 - pts[i][a], b1 = c[a] + 0.5 - pts[i][a];
        if (disp[a] == 0.0) {
          if (b0 > 0.0 || b1 < 0.0) t1 = -1.0;
          continue;
        }
        double ta = b0 / disp[a], tb = b1 / disp[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      if (t0 <= t1) {
        Coord w = c;
        min_d = std::min(min_d, t.Normalize(w) ? static_cast<double>(g.distance[t.Index(w)]) : 0.0);
      }
      int a = rank - 1;
      while (a >= 0 && c[a] == hi[a]) {
        c[a] = lo[a];
        --a;
      }
      if (a < 0) break;
      ++c[a];
    }
  }
  return min_d;
}

TEST(ChordMinDistanceTest, EqualsClosedBoxBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int generic = 0, lattice = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const bool three_d = trial % 2 == 1;
    const GridTopology t =
        three_d ? Topo({12, 10, 9}, {false, false, true}) : Topo({20, 16}, {true, false});
    std::vector<uint8_t> occ(t.Cells(), 0);
    AddRandomBoxes(t, 4, 2, rng, occ);
    const CSpaceGrid g = MakeGrid(t, occ);
    CellPoint a{}, b{};
    const bool on_lattice = trial % 4 >= 2;  // cell centres and half-integers: exact ties
    for (int k = 0; k < t.Rank(); ++k) {
      const double ua = unit(rng) * (t.Dim(k) - 1), ub = unit(rng) * (t.Dim(k) - 1);
      a[k] = on_lattice ? std::round(2 * ua) / 2 : ua;
      b[k] = on_lattice ? std::round(2 * ub) / 2 : ub;
    }
    const double ours = ChordMinDistance(g, a, b), brute = ClosedBoxMin(g, {a, b});
    if (on_lattice) {
      EXPECT_LE(ours, brute) << "trial " << trial << ": never more optimistic";
      lattice += ours == brute;
    } else {
      EXPECT_EQ(ours, brute) << "trial " << trial;
      ++generic;
    }
    EXPECT_LT(ChordMinDistance(g, a, b, ours + 1e-3), ours + 1e-3) << "early stop below the bar";
  }
  EXPECT_EQ(generic, 200);
  EXPECT_GE(lattice, 190) << "exact ties agree with the brute force almost always";
}

TEST(ShortcutTest, TautPathIsNoSlowerNoNearerAndShorter) {
  std::mt19937 rng(7);
  int shortened = 0, cases = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const bool three_d = trial % 3 == 2;
    const GridTopology t = three_d ? Topo({24, 24, 16}, {false, false, true}) : Topo({64, 48});
    std::vector<uint8_t> occ(t.Cells(), 0);
    AddRandomBoxes(t, three_d ? 6 : 10, 5, rng, occ);
    const CSpaceGrid g = MakeGrid(t, occ);
    std::vector<int64_t> free_cells;
    for (int64_t c = 0; c < t.Cells(); ++c) {
      if (g.distance[c] > 3.0f) free_cells.push_back(c);
    }
    if (free_cells.size() < 2) continue;
    const PlanRequest req{.start = free_cells[rng() % free_cells.size()],
                          .goal = free_cells[rng() % free_cells.size()]};
    SkeletonAStar raw({.skeleton = {.delta = 2.0}});
    const PlanResult r = raw.Plan(g, req);
    if (r.status != PlanStatus::kSuccess || r.cells.size() < 3) continue;
    ++cases;
    std::vector<CellPoint> pts;
    for (int64_t c : r.cells) {
      const Coord cc = t.Coords(c);
      CellPoint u{};
      for (int a = 0; a < t.Rank(); ++a) u[a] = cc[a];
      pts.push_back(u);
    }
    const double floor = 6.0;
    EXPECT_EQ(ShortcutAboveClearance(g, pts, 0.0), pts) << "floor 0: unchanged";
    const std::vector<CellPoint> taut = ShortcutAboveClearance(g, pts, floor);
    ASSERT_GE(taut.size(), 2u);
    EXPECT_EQ(taut.front(), pts.front());
    EXPECT_EQ(taut.back(), pts.back());
    const double raw_cost = TimeCostAndMin(g, pts, floor).first;
    const auto [taut_cost, taut_min] = TimeCostAndMin(g, taut, floor);
    EXPECT_LE(taut_cost, raw_cost * 1.01) << "trial " << trial;
    EXPECT_GE(taut_min, std::min(floor, ClosedBoxMin(g, pts)) - 1e-9) << "trial " << trial;
    const PathMetrics mr = EvaluatePath(g, pts), mt = EvaluatePath(g, taut);
    EXPECT_LE(mt.length, mr.length + 1e-9) << "trial " << trial;
    shortened += mt.length < 0.95 * mr.length;
    // Through the planner option: the same path, cells still a connected chain.
    SkeletonAStar pulled({.skeleton = {.delta = 2.0}, .shortcut_floor = floor});
    const PlanResult p = pulled.Plan(g, req);
    ASSERT_EQ(p.status, PlanStatus::kSuccess);
    EXPECT_EQ(p.cells.front(), req.start);
    EXPECT_EQ(p.cells.back(), req.goal);
    EXPECT_TRUE(Connected(t, p.cells, Connectivity::kFull)) << "trial " << trial;
    EXPECT_NEAR(p.length, mt.length, 1e-9);
  }
  EXPECT_GE(cases, 12);
  EXPECT_GE(shortened, cases / 2) << "skeleton paths wiggle: most get >= 5 % shorter";
}

TEST(OutcomeTest, ReportsEveryNoPathReason) {
  const GridTopology t = Topo({21, 41});
  std::vector<uint8_t> occ(t.Cells(), 0);
  FillBox(t, occ, {0, 20}, {20, 20});     // a full wall: two rooms
  FillBox(t, occ, {9, 20}, {11, 20}, 0);  // with a 3-cell door
  const CSpaceGrid g = MakeGrid(t, occ);
  const PlanRequest ok{.start = t.Index({10, 5}), .goal = t.Index({10, 35})};
  SkeletonAStar small({.skeleton = {.delta = 1.0}});
  SkeletonAStar big({.skeleton = {.delta = 3.0}});
  InflatedAStar inf_small({.skeleton = {.delta = 1.0}});
  InflatedAStar inf_big({.skeleton = {.delta = 3.0}});
  EXPECT_EQ(small.Plan(g, ok).status, PlanStatus::kSuccess);
  EXPECT_EQ(inf_small.Plan(g, ok).status, PlanStatus::kSuccess);
  const PlanResult unreachable = big.Plan(g, ok);
  EXPECT_EQ(unreachable.status, PlanStatus::kGoalUnreachable);
  EXPECT_NE(unreachable.detail.find("delta"), std::string::npos) << unreachable.detail;
  EXPECT_EQ(inf_big.Plan(g, ok).status, PlanStatus::kGoalUnreachable);

  std::vector<Planner*> planners{&small, &inf_small};
  OmplPlanner rrt({.algorithm = OmplAlgorithm::kRrtConnect, .time_limit_s = 0.2});
  planners.push_back(&rrt);
  for (Planner* dut : planners) {
    SCOPED_TRACE(dut->Name());
    EXPECT_EQ(dut->Plan(g, {.start = t.Index({0, 20}), .goal = ok.goal}).status,
              PlanStatus::kStartInCollision);
    EXPECT_EQ(dut->Plan(g, {.start = ok.start, .goal = t.Index({5, 20})}).status,
              PlanStatus::kGoalInCollision);
    EXPECT_EQ(dut->Plan(g, {.start = -1, .goal = ok.goal}).status, PlanStatus::kInvalidInput);
    EXPECT_EQ(dut->Plan(g, {.start = ok.start, .goal = t.Cells()}).status,
              PlanStatus::kInvalidInput);
    CSpaceGrid bad = g;
    bad.distance.pop_back();
    EXPECT_EQ(dut->Plan(bad, ok).status, PlanStatus::kInvalidInput);
    const PlanResult same = dut->Plan(g, {.start = ok.start, .goal = ok.start});
    EXPECT_EQ(same.status, PlanStatus::kSuccess);
    EXPECT_EQ(same.cells.size(), 1U);
  }
  // Closed door: RRTConnect cannot prove infeasibility, it times out.
  std::vector<uint8_t> closed = occ;
  FillBox(t, closed, {0, 20}, {20, 20});
  const CSpaceGrid gc = MakeGrid(t, closed);
  EXPECT_EQ(small.Plan(gc, ok).status, PlanStatus::kGoalUnreachable);
  EXPECT_EQ(rrt.Plan(gc, ok).status, PlanStatus::kTimeout);
}

TEST(OmplPlannerTest, RrtConnectAndPrmSolveOnPeriodicGrids) {
  const GridTopology t = Topo({25, 30, 24}, {false, false, true});
  std::vector<uint8_t> occ(t.Cells(), 0);
  FillBox(t, occ, {0, 12, 0}, {18, 14, 23});
  const CSpaceGrid g = MakeGrid(t, occ);
  const PlanRequest req{.start = t.Index({3, 3, 22}), .goal = t.Index({3, 27, 2})};
  for (const OmplAlgorithm alg : {OmplAlgorithm::kRrtConnect, OmplAlgorithm::kPrm}) {
    OmplPlanner dut({.algorithm = alg, .time_limit_s = 2.0, .seed = 5});
    SCOPED_TRACE(dut.Name());
    const PlanResult r = dut.Plan(g, req);
    ASSERT_EQ(r.status, PlanStatus::kSuccess) << r.detail;
    EXPECT_EQ(r.cells.front(), req.start);
    EXPECT_EQ(r.cells.back(), req.goal);
    EXPECT_TRUE(Connected(t, r.cells, Connectivity::kFull));
    for (const int64_t c : r.cells) EXPECT_EQ(occ[c], 0);
    EXPECT_TRUE(r.joints.front().isApprox(g.JointsOfCell(req.start)));
    EXPECT_TRUE(r.joints.back().isApprox(g.JointsOfCell(req.goal)));
    EXPECT_GT(r.min_clearance, 0.0);
    EXPECT_GT(r.length, 0.0);
    std::cout << dut.Name() << ": len " << r.length << " D_cumul " << r.cumulative_clearance
              << " time " << r.plan_time_s * 1e3 << " ms\n";
  }
}

// The Baxter-size 4-D grid: q1..q4 at 10 degree steps, E0 (axis 2) a full turn.
CSpaceGrid BaxterScene(std::vector<uint8_t>* occ_out) {
  const GridTopology t = Topo({20, 19, 36, 16}, {false, false, true, false});
  std::vector<uint8_t> occ(t.Cells(), 0);
  FillBox(t, occ, {0, 0, 0, 0}, {19, 3, 35, 15});     // a table under low shoulder pitch
  FillBox(t, occ, {6, 8, 0, 0}, {9, 11, 35, 9});      // a machine column
  FillBox(t, occ, {12, 6, 10, 4}, {15, 14, 20, 12});  // a press
  FillBox(t, occ, {2, 12, 24, 0}, {5, 18, 30, 6});    // a cart
  if (occ_out) *occ_out = occ;
  CSpaceGrid g = MakeGrid(t, occ);
  const double step = 10.0 * 3.14159265358979 / 180.0;
  g.origin = {-1.70, -2.15, -3.05, -0.05};
  g.resolution = {step, step, step, step};
  return g;
}

TEST(SkeletonAStarTest, BaxterGridIsFastAndReplansIncrementally) {
  std::vector<uint8_t> occ;
  const CSpaceGrid g = BaxterScene(&occ);
  const GridTopology& t = g.topology;
  const PlanRequest req{.start = t.Index({2, 6, 3, 12}), .goal = t.Index({17, 16, 28, 2})};
  SkeletonAStar dut({.skeleton = {.delta = 2.0}});
  const PlanResult cold = dut.Plan(g, req);
  ExpectValidPath(g, req, cold, 2.0, Connectivity::kFull);
  const PlanResult warm = dut.Plan(g, req);
  ASSERT_EQ(warm.status, PlanStatus::kSuccess);
  EXPECT_EQ(warm.skeleton_evaluations, 0);
  EXPECT_EQ(warm.cells, cold.cells);
  InflatedAStar inf({.skeleton = {.delta = 2.0}});
  const PlanResult base_cold = inf.Plan(g, req);
  const PlanResult base = inf.Plan(g, req);
  ASSERT_EQ(base.status, PlanStatus::kSuccess);
  std::cout << "inflated A* cold " << base_cold.plan_time_s * 1e3 << " ms\n";
  std::cout << "4-D cold plan " << cold.plan_time_s * 1e3 << " ms (" << cold.skeleton_evaluations
            << " skeleton cells evaluated, " << cold.expanded << " expanded, " << cold.cells.size()
            << " cells); warm " << warm.plan_time_s * 1e3 << " ms; inflated A* "
            << base.plan_time_s * 1e3 << " ms\n";
  EXPECT_LT(cold.plan_time_s, 0.5);  // loose: shared machine; the target (10 ms) is reported

  // A human hand appears: D changes locally; the memo keeps the rest.
  std::vector<uint8_t> occ2 = occ;
  FillBox(t, occ2, {10, 14, 0, 12}, {11, 15, 3, 13});
  CSpaceGrid g2 = MakeGrid(t, occ2);
  g2.origin = g.origin;
  g2.resolution = g.resolution;
  const PlanResult re = dut.Plan(g2, req);
  EXPECT_FALSE(dut.last_rebuilt());
  EXPECT_GT(dut.last_update().invalidated, 0);
  EXPECT_GT(dut.last_update().retained, 0);
  SkeletonAStar fresh({.skeleton = {.delta = 2.0}});
  const PlanResult ref = fresh.Plan(g2, req);
  ExpectValidPath(g2, req, re, 2.0, Connectivity::kFull);
  ASSERT_EQ(ref.status, PlanStatus::kSuccess);
  EXPECT_NEAR(re.length, ref.length, 1e-9);
  EXPECT_LT(re.skeleton_evaluations, ref.skeleton_evaluations);
  std::cout << "replan " << re.plan_time_s * 1e3 << " ms, " << re.skeleton_evaluations
            << " evaluated (changed " << dut.last_update().changed_cells << ", invalidated "
            << dut.last_update().invalidated << ", retained " << dut.last_update().retained
            << "); from scratch " << ref.plan_time_s * 1e3 << " ms, " << ref.skeleton_evaluations
            << " evaluated\n";
}

}  // namespace
}  // namespace ilot::planning
