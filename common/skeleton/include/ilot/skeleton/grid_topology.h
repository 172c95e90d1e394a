// Index arithmetic for N-D C-space grids (1..6 axes) shared by the skeleton, the planners and
// their tests: flat index <-> coordinates, axis steps with wrapping on periodic axes (revolute
// joints covering a full turn), minimal-image displacements and their weighted lengths.
//
//   auto topo = ilot::skeleton::GridTopology::Create({20, 19, 36, 16}, {false, false, true,
//   false}); int64_t next = topo->Step(cell, /*axis=*/2, /*dir=*/+1);  // wraps from 35 to 0
//
// Layout: row-major, the LAST axis varies fastest (same as ilot/edt/edt.h).
// Lengths are in "weighted cells": one step along axis a has length weights[a] (default 1),
// the unit of the distance map D produced by ilot::edt with the same weights.
// Thread-safety: immutable after Create, safe to share between threads.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"

namespace ilot::skeleton {

inline constexpr int kMaxDims = 6;
using Coord = std::array<int, kMaxDims>;

class GridTopology {
 public:
  /// Rank 0, no cells (the default value); real topologies come from Create().
  GridTopology() = default;
  /// @returns InvalidArgument when rank is 0 or > kMaxDims, a dim < 1, a weight <= 0, the
  /// periodic/weights vectors are neither empty nor of rank size, or the cell count exceeds
  /// INT32_MAX (projection maps are int32).
  static absl::StatusOr<GridTopology> Create(std::vector<int> dims, std::vector<bool> periodic = {},
                                             std::vector<float> weights = {});

  [[nodiscard]] int Rank() const { return rank_; }
  [[nodiscard]] int64_t Cells() const { return cells_; }
  [[nodiscard]] int Dim(int axis) const { return dims_[axis]; }
  [[nodiscard]] bool Periodic(int axis) const { return periodic_[axis]; }
  [[nodiscard]] double Weight(int axis) const { return weights_[axis]; }
  [[nodiscard]] bool UniformWeights() const { return uniform_weights_; }
  [[nodiscard]] int64_t Stride(int axis) const { return strides_[axis]; }
  [[nodiscard]] const std::vector<int>& dims() const { return dims_vec_; }

  /// Coordinates of `cell`; entries past Rank() are set to 0. A cell outside [0, Cells()) is a
  /// caller bug: checked, it aborts with a message (ilot/util/check.h).
  [[nodiscard]] Coord Coords(int64_t cell) const;
  /// Flat index of in-range coordinates.
  [[nodiscard]] int64_t Index(const Coord& c) const;
  /// Wraps periodic coordinates into range; returns false if a non-periodic one is out of range.
  [[nodiscard]] bool Normalize(Coord& c) const;
  /// Neighbour of `cell` one step along `axis` (dir = +1 or -1); -1 past a non-periodic border.
  [[nodiscard]] int64_t Step(int64_t cell, int axis, int dir) const;
  /// Minimal-image displacement b - a: periodic axes give values in (-n/2, n/2].
  [[nodiscard]] Coord Displacement(const Coord& a, const Coord& b) const;
  /// Same for continuous coordinates (cell units), written to out[0..Rank()).
  void Displacement(const double* a, const double* b, double* out) const;
  /// Weighted squared Euclidean length of a displacement.
  [[nodiscard]] double SquaredLength(const Coord& d) const;
  [[nodiscard]] double SquaredLength(const double* d) const;
  /// Weighted Euclidean distance between two cells (minimal image on periodic axes).
  [[nodiscard]] double Distance(int64_t a, int64_t b) const;

 private:
  int rank_ = 0;
  int64_t cells_ = 0;
  std::array<int, kMaxDims> dims_{};
  std::array<bool, kMaxDims> periodic_{};
  std::array<double, kMaxDims> weights_{};
  std::array<int64_t, kMaxDims> strides_{};
  bool uniform_weights_ = true;
  std::vector<int> dims_vec_;
};

}  // namespace ilot::skeleton
