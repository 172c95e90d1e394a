#include "ilot/planning/planner.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace ilot::planning {
namespace {

/// Walks the straight chord a -> b (minimal image) in n = ceil(span / step) equal steps and calls
/// visit(sample point, step time length) for samples 1..n; stops early when visit returns false.
/// The time length is the largest joint displacement of the step (joint units, grid.resolution):
/// each joint is driven within its own speed limit, so at a common limit v the
/// step takes (time length) / v. Returns false iff it stopped early.
template <typename Visit>
bool WalkChord(const CSpaceGrid& grid, const CellPoint& a, const CellPoint& b, double step,
               Visit&& visit) {
  const int rank = grid.topology.Rank();
  double disp[kMaxDims] = {};
  grid.topology.Displacement(a.data(), b.data(), disp);
  double span = 0.0, joint_span = 0.0;
  for (int k = 0; k < rank; ++k) {
    span = std::max(span, std::abs(disp[k]));
    const double res =
        grid.resolution.empty() ? 1.0 : std::abs(grid.resolution[static_cast<size_t>(k)]);
    joint_span = std::max(joint_span, std::abs(disp[k]) * res);
  }
  const int n = std::max(1, static_cast<int>(std::ceil(span / step)));
  const double dt = joint_span / n;
  for (int s = 1; s <= n; ++s) {
    CellPoint p{};
    for (int k = 0; k < rank; ++k) p[k] = a[k] + disp[k] * s / n;
    if (!visit(p, dt)) return false;
  }
  return true;
}

/// A polyline and, per segment, the clearance it must keep: the original path's segments keep
/// their own, a chord keeps the threshold it was accepted at, and pieces of
/// a resampled chord inherit it, so repeated passes never lower the bar.
struct Polyline {
  std::vector<CellPoint> pts;
  std::vector<double> keep;  // size pts.size() - 1
};

/// One greedy pass of ShortcutAboveClearance from in.pts.front(); also returns the cost.
Polyline ShortcutPass(const CSpaceGrid& grid, const Polyline& in, double floor,
                      const StopCondition& stop, double* cost_out) {
  // Travel-time cost of a sample: the speed modulation drives each joint at up to
  // lambda sqrt(min(D, floor)), so time per unit of the largest joint displacement is
  // proportional to 1 / sqrt(min(D, floor)) (lambda cancels).
  auto cost = [floor](double d) { return 1.0 / std::sqrt(std::clamp(d, 1e-6, floor)); };
  constexpr double kStep = 0.25;
  // A chord that fails rarely succeeds again farther on: the scan stops after this many
  // consecutive failures.
  constexpr int kPatience = 8;
  // A chord must save this share of its stretch's time: clearance is not traded for nothing.
  constexpr double kMinGain = 0.005;
  const std::vector<CellPoint>& path = in.pts;
  const size_t n = path.size();
  std::vector<double> prefix(n, 0.0);
  for (size_t i = 0; i + 1 < n; ++i) {
    double c = 0.0;
    WalkChord(grid, path[i], path[i + 1], kStep, [&](const CellPoint& p, double dt) {
      c += dt * cost(grid.DistanceAt(p));
      return true;
    });
    prefix[i + 1] = prefix[i] + c;
  }
  Polyline out{.pts = {path[0]}, .keep = {}};
  double total = 0.0;
  size_t i = 0;
  while (i + 1 < n) {
    if (stop()) {  // keep the rest of the input as it is
      for (size_t k = i + 1; k < n; ++k) {
        out.pts.push_back(path[k]);
        out.keep.push_back(in.keep[k - 1]);
      }
      total += prefix[n - 1] - prefix[i];
      break;
    }
    size_t best = i + 1;
    double best_cost = prefix[i + 1] - prefix[i], best_keep = in.keep[i];
    double stretch_keep = in.keep[i];
    int failures = 0;
    for (size_t j = i + 2; j < n && failures < kPatience; ++j) {
      stretch_keep = std::min(stretch_keep, in.keep[j - 1]);
      const double threshold = std::min(floor, stretch_keep);
      const double budget = (prefix[j] - prefix[i]) * (1.0 - kMinGain);
      double c = 0.0;
      const bool ok = WalkChord(grid, path[i], path[j], kStep,
                                [&](const CellPoint& p, double dt) {
                                  c += dt * cost(grid.DistanceAt(p));
                                  return c <= budget;
                                }) &&
                      ChordMinDistance(grid, path[i], path[j], threshold) >= threshold;
      if (ok) {
        best = j;
        best_cost = c;
        best_keep = threshold;
        failures = 0;
      } else {
        ++failures;
      }
    }
    out.pts.push_back(path[best]);
    out.keep.push_back(best_keep);
    total += best_cost;
    i = best;
  }
  *cost_out = total;
  return out;
}

Polyline Reversed(Polyline p) {
  std::reverse(p.pts.begin(), p.pts.end());
  std::reverse(p.keep.begin(), p.keep.end());
  return p;
}

/// Points every <= `spacing` cells along the polyline (its vertices included, exactly; the
/// others wrapped into [0, n) on periodic axes).
Polyline Resample(const CSpaceGrid& grid, const Polyline& in, double spacing) {
  const GridTopology& t = grid.topology;
  Polyline out{.pts = {in.pts[0]}, .keep = {}};
  for (size_t i = 0; i + 1 < in.pts.size(); ++i) {
    WalkChord(grid, in.pts[i], in.pts[i + 1], spacing, [&](CellPoint p, double) {
      for (int a = 0; a < t.Rank(); ++a) {
        if (t.Periodic(a)) p[a] -= t.Dim(a) * std::floor(p[a] / t.Dim(a));
      }
      out.pts.push_back(p);
      out.keep.push_back(in.keep[i]);
      return true;
    });
    out.pts.back() = in.pts[i + 1];
  }
  return out;
}

}  // namespace

std::string_view PlanStatusName(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess:
      return "SUCCESS";
    case PlanStatus::kInvalidInput:
      return "INVALID_INPUT";
    case PlanStatus::kStartInCollision:
      return "START_IN_COLLISION";
    case PlanStatus::kGoalInCollision:
      return "GOAL_IN_COLLISION";
    case PlanStatus::kGoalUnreachable:
      return "GOAL_UNREACHABLE";
    case PlanStatus::kTimeout:
      return "TIMEOUT";
    case PlanStatus::kStopped:
      return "STOPPED";
  }
  return "UNKNOWN";
}

PlanStatus CheckRequest(const CSpaceGrid& grid, const PlanRequest& request, std::string* detail) {
  if (auto st = grid.Validate(); !st.ok()) {
    *detail = std::string(st.message());
    return PlanStatus::kInvalidInput;
  }
  const int64_t n = grid.topology.Cells();
  if (request.start < 0 || request.start >= n || request.goal < 0 || request.goal >= n) {
    *detail =
        absl::StrCat("start ", request.start, " / goal ", request.goal, " outside [0, ", n, ")");
    return PlanStatus::kInvalidInput;
  }
  if (grid.occupancy[request.start] != 0 || !(grid.distance[request.start] > 0.0F)) {
    *detail = "start cell is a C-obstacle";
    return PlanStatus::kStartInCollision;
  }
  if (grid.occupancy[request.goal] != 0 || !(grid.distance[request.goal] > 0.0F)) {
    *detail = "goal cell is a C-obstacle";
    return PlanStatus::kGoalInCollision;
  }
  return PlanStatus::kSuccess;
}

void FinishGridPath(const CSpaceGrid& grid, PlanResult& result) {
  std::vector<CellPoint> pts;
  pts.reserve(result.cells.size());
  result.joints.clear();
  result.joints.reserve(result.cells.size());
  for (const int64_t c : result.cells) {
    const Coord cc = grid.topology.Coords(c);
    CellPoint u{};
    for (int a = 0; a < grid.topology.Rank(); ++a) u[a] = cc[a];
    pts.push_back(u);
    result.joints.push_back(grid.JointsOf(u));
  }
  const PathMetrics m = EvaluatePath(grid, pts);
  result.length = m.length;
  result.min_clearance = m.min_clearance;
  result.cumulative_clearance = m.cumulative_clearance;
}

void FinishPolylinePath(const CSpaceGrid& grid, std::span<const CellPoint> pts,
                        PlanResult& result) {
  result.cells.clear();
  result.joints.clear();
  for (const CellPoint& u : pts) result.joints.push_back(grid.JointsOf(u));
  auto add = [&](const CellPoint& p) {
    const int64_t c = grid.CellOf(p);
    if (c >= 0 && (result.cells.empty() || result.cells.back() != c)) result.cells.push_back(c);
  };
  if (!pts.empty()) add(pts[0]);
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    WalkChord(grid, pts[i], pts[i + 1], 0.5, [&](const CellPoint& p, double) {
      add(p);
      return true;
    });
  }
  const PathMetrics m = EvaluatePath(grid, pts);
  result.length = m.length;
  result.min_clearance = m.min_clearance;
  result.cumulative_clearance = m.cumulative_clearance;
}

std::vector<CellPoint> ShortcutAboveClearance(const CSpaceGrid& grid,
                                              std::span<const CellPoint> path, double floor,
                                              const StopCondition& stop) {
  if (!(floor > 0.0) || path.size() < 3) return {path.begin(), path.end()};
  // Greedy passes from either end (the cheaper one wins, so both directions of a round trip
  // get the same quality), repeated on the resampled result while that still gains > 0.1 %:
  // corners then move off the original path's vertices.
  Polyline input{.pts = {path.begin(), path.end()}, .keep = {}};
  // The original segments keep their clearance as EvaluatePath measures it (samples), chords
  // are checked on every cell they touch: a pulled path's reported min clearance is never
  // below min(floor, the original's).
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    double m = grid.DistanceAt(path[i]);
    WalkChord(grid, path[i], path[i + 1], 0.25, [&](const CellPoint& p, double) {
      m = std::min(m, grid.DistanceAt(p));
      return true;
    });
    input.keep.push_back(m);
  }
  Polyline best = input;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int pass = 0; pass < 4; ++pass) {
    double fwd_cost = 0.0, rev_cost = 0.0;
    Polyline fwd = ShortcutPass(grid, input, floor, stop, &fwd_cost);
    Polyline rev = Reversed(ShortcutPass(grid, Reversed(input), floor, stop, &rev_cost));
    if (rev_cost < fwd_cost) {
      fwd = std::move(rev);
      fwd_cost = rev_cost;
    }
    const bool gained = fwd_cost < best_cost * (1.0 - 1e-3);
    if (fwd_cost < best_cost) {
      best = std::move(fwd);
      best_cost = fwd_cost;
    }
    if (!gained || stop()) break;
    input = Resample(grid, best, 1.0);
  }
  return best.pts;
}

}  // namespace ilot::planning
