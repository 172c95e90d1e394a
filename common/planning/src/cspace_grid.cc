#include "ilot/planning/cspace_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace ilot::planning {
namespace {

double Origin(const CSpaceGrid& g, int a) { return g.origin.empty() ? 0.0 : g.origin[a]; }
double Resolution(const CSpaceGrid& g, int a) {
  return g.resolution.empty() ? 1.0 : g.resolution[a];
}

}  // namespace

absl::Status CSpaceGrid::Validate() const {
  const int64_t n = topology.Cells();
  const size_t rank = static_cast<size_t>(topology.Rank());
  if (n == 0) return absl::InvalidArgumentError("empty topology");
  if (static_cast<int64_t>(occupancy.size()) != n || static_cast<int64_t>(distance.size()) != n ||
      static_cast<int64_t>(nearest.size()) != n) {
    return absl::InvalidArgumentError(absl::StrCat("occupancy, distance and nearest need ", n,
                                                   " cells; got ", occupancy.size(), ", ",
                                                   distance.size(), ", ", nearest.size()));
  }
  if (!origin.empty() && origin.size() != rank) {
    return absl::InvalidArgumentError("origin must be empty or one value per axis");
  }
  if (!resolution.empty() && resolution.size() != rank) {
    return absl::InvalidArgumentError("resolution must be empty or one value per axis");
  }
  for (const double r : resolution) {
    if (!(r > 0.0)) return absl::InvalidArgumentError("resolution must be > 0");
  }
  return absl::OkStatus();
}

Eigen::VectorXd CSpaceGrid::JointsOf(const CellPoint& u) const {
  Eigen::VectorXd q(topology.Rank());
  for (int a = 0; a < topology.Rank(); ++a) q[a] = Origin(*this, a) + Resolution(*this, a) * u[a];
  return q;
}

Eigen::VectorXd CSpaceGrid::JointsOfCell(int64_t cell) const {
  const Coord c = topology.Coords(cell);
  CellPoint u{};
  for (int a = 0; a < topology.Rank(); ++a) u[a] = c[a];
  return JointsOf(u);
}

CellPoint CSpaceGrid::CoordsOf(const Eigen::VectorXd& q) const {
  CellPoint u{};
  for (int a = 0; a < topology.Rank() && a < q.size(); ++a) {
    u[a] = (q[a] - Origin(*this, a)) / Resolution(*this, a);
    if (topology.Periodic(a)) {
      const double n = topology.Dim(a);
      u[a] -= n * std::floor(u[a] / n);
    }
  }
  return u;
}

int64_t CSpaceGrid::CellOf(const CellPoint& u) const {
  Coord c{};
  for (int a = 0; a < topology.Rank(); ++a) {
    const double r = std::round(u[a]);
    if (!(std::abs(r) < 1e9)) return -1;
    c[a] = static_cast<int>(r);
  }
  if (!topology.Normalize(c)) return -1;
  return topology.Index(c);
}

double CSpaceGrid::DistanceAt(const CellPoint& u) const {
  const int64_t c = CellOf(u);
  return c < 0 ? 0.0 : static_cast<double>(distance[c]);
}

// Amanatides-Woo traversal in cell coordinates shifted by 0.5 (cell k spans [k, k + 1)).
double ChordMinDistance(const CSpaceGrid& grid, const CellPoint& a, const CellPoint& b,
                        double stop_below) {
  // Closed boxes: a cell touched only at a face, edge or corner counts (within kEps), so the
  // result never depends on how a sample exactly on a boundary would round.
  constexpr double kEps = 1e-9;
  const GridTopology& t = grid.topology;
  const int rank = t.Rank();
  double disp[kMaxDims] = {}, t_max[kMaxDims] = {}, t_delta[kMaxDims] = {};
  int step[kMaxDims] = {};
  t.Displacement(a.data(), b.data(), disp);
  Coord cell{};
  unsigned on_boundary = 0;  // axes where a lies on a cell boundary: it touches both sides
  for (int k = 0; k < rank; ++k) {
    const double u = a[k] + 0.5;
    cell[k] = static_cast<int>(std::floor(u));
    if (u - cell[k] < kEps) on_boundary |= 1u << k;
    if (disp[k] > 0) {
      step[k] = 1;
      t_delta[k] = 1.0 / disp[k];
      t_max[k] = (cell[k] + 1 - u) * t_delta[k];
    } else if (disp[k] < 0) {
      step[k] = -1;
      t_delta[k] = -1.0 / disp[k];
      t_max[k] = (u - cell[k]) * t_delta[k];
    } else {
      t_max[k] = std::numeric_limits<double>::infinity();
    }
  }
  double min_d = std::numeric_limits<double>::infinity();
  // Visits cell + offset[k] * (bit k of subset) for every non-empty subset of `axes`.
  auto visit_subsets = [&](unsigned axes, const int* offset) {
    for (unsigned sub = axes; sub != 0; sub = (sub - 1) & axes) {
      Coord c = cell;
      for (int k = 0; k < rank; ++k) {
        if (sub & (1u << k)) c[k] += offset[k];
      }
      min_d =
          std::min(min_d, t.Normalize(c)
                              ? static_cast<double>(grid.distance[static_cast<size_t>(t.Index(c))])
                              : 0.0);
    }
  };
  if (on_boundary != 0) {
    int minus_one[kMaxDims];
    std::fill(minus_one, minus_one + kMaxDims, -1);
    visit_subsets(on_boundary, minus_one);
  }
  while (true) {
    Coord c = cell;
    min_d = std::min(
        min_d,
        t.Normalize(c) ? static_cast<double>(grid.distance[static_cast<size_t>(t.Index(c))]) : 0.0);
    if (min_d < stop_below) return min_d;
    double t_min = std::numeric_limits<double>::infinity();
    for (int k = 0; k < rank; ++k) t_min = std::min(t_min, t_max[k]);
    if (!(t_min <= 1.0 + kEps)) return min_d;
    // Every axis crossing (within kEps) at t_min: the segment touches every combination.
    unsigned tied = 0;
    for (int k = 0; k < rank; ++k) {
      if (t_max[k] <= t_min + kEps) tied |= 1u << k;
    }
    if ((tied & (tied - 1)) != 0) {
      visit_subsets(tied, step);  // includes the full step, visited again below: harmless
      if (min_d < stop_below) return min_d;
    }
    for (int k = 0; k < rank; ++k) {
      if (tied & (1u << k)) {
        cell[k] += step[k];
        t_max[k] += t_delta[k];
      }
    }
  }
}

PathMetrics EvaluatePath(const CSpaceGrid& grid, std::span<const CellPoint> path) {
  PathMetrics m;
  if (path.empty()) return m;
  const int rank = grid.topology.Rank();
  double prev_d = grid.DistanceAt(path[0]);
  m.min_clearance = prev_d;
  double integral = 0.0;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    double disp[kMaxDims] = {};
    grid.topology.Displacement(path[i].data(), path[i + 1].data(), disp);
    double span = 0.0;
    for (int a = 0; a < rank; ++a) span = std::max(span, std::abs(disp[a]));
    const double seg_len = std::sqrt(grid.topology.SquaredLength(disp));
    const int n = std::max(1, static_cast<int>(std::ceil(span / 0.25)));
    for (int k = 1; k <= n; ++k) {
      CellPoint p{};
      for (int a = 0; a < rank; ++a) p[a] = path[i][a] + disp[a] * k / n;
      const double d = grid.DistanceAt(p);
      integral += 0.5 * (prev_d + d) * seg_len / n;
      m.min_clearance = std::min(m.min_clearance, d);
      prev_d = d;
    }
    m.length += seg_len;
  }
  m.cumulative_clearance = m.length > 0.0 ? integral / m.length : m.min_clearance;
  return m;
}

}  // namespace ilot::planning
