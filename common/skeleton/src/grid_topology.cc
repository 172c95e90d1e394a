#include "ilot/skeleton/grid_topology.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "ilot/util/check.h"

namespace ilot::skeleton {

absl::StatusOr<GridTopology> GridTopology::Create(std::vector<int> dims, std::vector<bool> periodic,
                                                  std::vector<float> weights) {
  const int rank = static_cast<int>(dims.size());
  if (rank < 1 || rank > kMaxDims) {
    return absl::InvalidArgumentError(
        absl::StrCat("grid rank must be 1..", kMaxDims, ", got ", rank));
  }
  if (!periodic.empty() && static_cast<int>(periodic.size()) != rank) {
    return absl::InvalidArgumentError("periodic must be empty or have one entry per axis");
  }
  if (!weights.empty() && static_cast<int>(weights.size()) != rank) {
    return absl::InvalidArgumentError("weights must be empty or have one entry per axis");
  }
  GridTopology t;
  t.rank_ = rank;
  t.dims_vec_ = dims;
  int64_t cells = 1;
  for (int a = 0; a < rank; ++a) {
    if (dims[a] < 1) return absl::InvalidArgumentError(absl::StrCat("dim ", a, " is ", dims[a]));
    const double w = weights.empty() ? 1.0 : static_cast<double>(weights[a]);
    if (!(w > 0.0) || !std::isfinite(w)) {
      return absl::InvalidArgumentError(absl::StrCat("weight ", a, " must be > 0"));
    }
    t.dims_[a] = dims[a];
    t.periodic_[a] = !periodic.empty() && periodic[a];
    t.weights_[a] = w;
    if (w != t.weights_[0]) t.uniform_weights_ = false;
    cells *= dims[a];
    if (cells > std::numeric_limits<int32_t>::max()) {
      return absl::InvalidArgumentError("grid has more than INT32_MAX cells");
    }
  }
  t.cells_ = cells;
  int64_t stride = 1;
  for (int a = rank - 1; a >= 0; --a) {
    t.strides_[a] = stride;
    stride *= dims[a];
  }
  return t;
}

Coord GridTopology::Coords(int64_t cell) const {
  ILOT_CHECK(cell >= 0 && cell < cells_, "GridTopology::Coords: cell outside the grid");
  Coord c{};
  for (int a = rank_ - 1; a >= 0; --a) {
    c[a] = static_cast<int>(cell % dims_[a]);
    cell /= dims_[a];
  }
  return c;
}

int64_t GridTopology::Index(const Coord& c) const {
  int64_t idx = 0;
  for (int a = 0; a < rank_; ++a) idx += strides_[a] * c[a];
  return idx;
}

bool GridTopology::Normalize(Coord& c) const {
  for (int a = 0; a < rank_; ++a) {
    if (c[a] >= 0 && c[a] < dims_[a]) continue;
    if (!periodic_[a]) return false;
    c[a] %= dims_[a];
    if (c[a] < 0) c[a] += dims_[a];
  }
  return true;
}

int64_t GridTopology::Step(int64_t cell, int axis, int dir) const {
  const int n = dims_[axis];
  const int64_t s = strides_[axis];
  const int ci = static_cast<int>((cell / s) % n);
  const int next = ci + dir;
  if (next >= 0 && next < n) return cell + dir * s;
  if (!periodic_[axis]) return -1;
  return next < 0 ? cell + (n - 1) * s : cell - (n - 1) * s;
}

Coord GridTopology::Displacement(const Coord& a, const Coord& b) const {
  Coord d{};
  for (int i = 0; i < rank_; ++i) {
    int v = b[i] - a[i];
    if (periodic_[i]) {
      const int n = dims_[i];
      if (2 * v > n) v -= n;
      if (2 * v <= -n) v += n;
    }
    d[i] = v;
  }
  return d;
}

void GridTopology::Displacement(const double* a, const double* b, double* out) const {
  for (int i = 0; i < rank_; ++i) {
    double v = b[i] - a[i];
    if (periodic_[i]) {
      const double n = dims_[i];
      v -= n * std::round(v / n);
    }
    out[i] = v;
  }
}

double GridTopology::SquaredLength(const Coord& d) const {
  double s = 0.0;
  for (int i = 0; i < rank_; ++i) {
    const double v = d[i] * weights_[i];
    s += v * v;
  }
  return s;
}

double GridTopology::SquaredLength(const double* d) const {
  double s = 0.0;
  for (int i = 0; i < rank_; ++i) {
    const double v = d[i] * weights_[i];
    s += v * v;
  }
  return s;
}

double GridTopology::Distance(int64_t a, int64_t b) const {
  return std::sqrt(SquaredLength(Displacement(Coords(a), Coords(b))));
}

}  // namespace ilot::skeleton
