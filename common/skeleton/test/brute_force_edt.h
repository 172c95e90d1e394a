// Test helper: exact distance map D and projection map P by brute force, the reference the
// skeleton and planning tests use (independent of ilot::edt). Only obstacle cells with a free
// axis neighbour are candidates: the nearest obstacle o of a free cell x always has one (the
// step from o towards x along the axis of largest |x - o| is closer to x, hence free).
// Ties go to the lowest flat index.
#pragma once
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "ilot/skeleton/grid_topology.h"

namespace ilot::skeleton::testing {

struct Maps {
  std::vector<float> distance;
  std::vector<int32_t> nearest;
};

inline Maps BruteForceEdt(const GridTopology& t, const std::vector<uint8_t>& occ) {
  const int64_t n = t.Cells();
  std::vector<int64_t> border;
  for (int64_t c = 0; c < n; ++c) {
    if (!occ[c]) continue;
    bool b = false;
    for (int a = 0; a < t.Rank() && !b; ++a) {
      for (int dir = -1; dir <= 1 && !b; dir += 2) {
        const int64_t nb = t.Step(c, a, dir);
        b = nb >= 0 && !occ[nb];
      }
    }
    if (b) border.push_back(c);
  }
  std::vector<Coord> bc;
  for (const int64_t b : border) bc.push_back(t.Coords(b));
  Maps m;
  m.distance.assign(n, 0.0F);
  m.nearest.assign(n, -1);
  for (int64_t c = 0; c < n; ++c) {
    if (occ[c]) {
      m.nearest[c] = static_cast<int32_t>(c);
      continue;
    }
    const Coord cc = t.Coords(c);
    double best = std::numeric_limits<double>::infinity();
    int64_t arg = -1;
    for (size_t i = 0; i < border.size(); ++i) {
      const double d2 = t.SquaredLength(t.Displacement(cc, bc[i]));
      if (d2 < best) {
        best = d2;
        arg = border[i];
      }
    }
    m.distance[c] = static_cast<float>(std::sqrt(best));
    m.nearest[c] = static_cast<int32_t>(arg);
  }
  return m;
}

}  // namespace ilot::skeleton::testing

namespace ilot::skeleton::testing {

/// Calls f(c) for every coordinate c of the closed box [lo, hi] of a rank-`rank` grid (last axis
/// fastest); c may lie outside the grid.
template <typename F>
void ForEachInBox(int rank, const Coord& lo, const Coord& hi, F&& f) {
  Coord c = lo;
  while (true) {
    f(c);
    int a = rank - 1;
    while (a >= 0 && c[a] == hi[a]) {
      c[a] = lo[a];
      --a;
    }
    if (a < 0) return;
    ++c[a];
  }
}

/// Marks `count` random axis-aligned boxes (half-size 0..max_half per axis) as obstacles.
template <typename Rng>
void AddRandomBoxes(const GridTopology& t, int count, int max_half, Rng& rng,
                    std::vector<uint8_t>& occ) {
  for (int b = 0; b < count; ++b) {
    Coord lo{}, hi{};
    for (int a = 0; a < t.Rank(); ++a) {
      const int c = static_cast<int>(rng() % static_cast<uint64_t>(t.Dim(a)));
      const int h = static_cast<int>(rng() % static_cast<uint64_t>(max_half + 1));
      lo[a] = c - h;
      hi[a] = c + h;
    }
    ForEachInBox(t.Rank(), lo, hi, [&](Coord w) {
      if (t.Normalize(w)) occ[t.Index(w)] = 1;
    });
  }
}

/// Sets the cells of the closed box [lo, hi] (in the grid, no wrapping) to `v`.
inline void FillBox(const GridTopology& t, std::vector<uint8_t>& occ, Coord lo, Coord hi,
                    uint8_t v = 1) {
  ForEachInBox(t.Rank(), lo, hi, [&](const Coord& c) { occ[t.Index(c)] = v; });
}

}  // namespace ilot::skeleton::testing

#include <algorithm>

namespace ilot::skeleton::testing {

/// Exact EDT by separable lower envelopes of parabolas (Felzenszwalb-Huttenlocher), carrying the
/// projection; periodic lines are unrolled three times. A fast test reference for big grids,
/// checked against BruteForceEdt in skeleton_test (ties may pick another nearest cell).
inline Maps SeparableEdt(const GridTopology& t, const std::vector<uint8_t>& occ) {
  const int64_t n = t.Cells();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> f(n);
  std::vector<int32_t> src(n);
  for (int64_t c = 0; c < n; ++c) {
    f[c] = occ[c] ? 0.0 : inf;
    src[c] = occ[c] ? static_cast<int32_t>(c) : -1;
  }
  std::vector<double> lf, z;
  std::vector<int> v;
  std::vector<int64_t> lidx;
  for (int axis = 0; axis < t.Rank(); ++axis) {
    const int len = t.Dim(axis);
    const int64_t stride = t.Stride(axis);
    const int reps = t.Periodic(axis) ? 3 : 1;
    const int m = len * reps;
    const double w2 = t.Weight(axis) * t.Weight(axis);
    const int off = t.Periodic(axis) ? len : 0;
    for (int64_t base = 0; base < n; ++base) {
      if ((base / stride) % len != 0) continue;  // line starts only
      lf.assign(m, inf);
      lidx.assign(m, -1);
      for (int p = 0; p < m; ++p) {
        const int64_t c = base + (p % len) * stride;
        lf[p] = f[c];
        lidx[p] = src[c];
      }
      v.assign(m, 0);
      z.assign(m + 1, 0.0);
      int k = -1;
      for (int p = 0; p < m; ++p) {
        if (lf[p] == inf) continue;
        double s = 0.0;
        while (k >= 0) {
          const int q = v[k];
          s = ((lf[p] + w2 * p * p) - (lf[q] + w2 * q * q)) / (2.0 * w2 * (p - q));
          if (s <= z[k]) {
            --k;
          } else {
            break;
          }
        }
        if (k < 0) {
          k = 0;
          v[0] = p;
          z[0] = -inf;
          z[1] = inf;
        } else {
          ++k;
          v[k] = p;
          z[k] = s;
          z[k + 1] = inf;
        }
      }
      if (k < 0) continue;
      int j = 0;
      for (int q = off; q < off + len; ++q) {
        while (z[j + 1] < q) ++j;
        const int64_t c = base + (q - off) * stride;
        const double dq = q - v[j];
        f[c] = w2 * dq * dq + lf[v[j]];
        src[c] = static_cast<int32_t>(lidx[v[j]]);
      }
    }
  }
  Maps out;
  out.distance.resize(n);
  out.nearest = src;
  for (int64_t c = 0; c < n; ++c) out.distance[c] = static_cast<float>(std::sqrt(f[c]));
  return out;
}

}  // namespace ilot::skeleton::testing
