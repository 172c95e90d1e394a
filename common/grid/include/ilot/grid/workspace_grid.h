// The workspace grid: cubic cells in the robot base frame (frame 0), robot-centred as in the
// thesis. Cell (i, j, k) spans origin + [i, i+1) * cell along x (j along y, k along z); the flat
// index is i + nx * (j + ny * k) (x fastest).
//   ilot::grid::WorkspaceGrid g{{-1.0125, -1.0125, -0.6625}, 0.025, {81, 81, 61}};
//   Eigen::Vector3d c = g.Center(g.Flat(40, 40, 30));
#pragma once
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>

namespace ilot::grid {

/// Limits every reader of a grid (files, flags, the wire) enforces.
inline constexpr int kMaxCellsPerAxis = 1024;
inline constexpr int64_t kMaxCells = 64'000'000;

struct WorkspaceGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< corner of cell (0,0,0), metres
  double cell = 0.025;                               ///< cell edge, metres
  std::array<int, 3> dims{0, 0, 0};

  [[nodiscard]] int64_t Cells() const { return int64_t{dims[0]} * dims[1] * dims[2]; }
  [[nodiscard]] int64_t Flat(int i, int j, int k) const {
    return i + int64_t{dims[0]} * (j + int64_t{dims[1]} * k);
  }
  [[nodiscard]] std::array<int, 3> Unflat(int64_t f) const {
    const int i = static_cast<int>(f % dims[0]);
    const int64_t r = f / dims[0];
    return {i, static_cast<int>(r % dims[1]), static_cast<int>(r / dims[1])};
  }
  [[nodiscard]] Eigen::Vector3d Center(int64_t f) const {
    const auto ijk = Unflat(f);
    return origin + cell * Eigen::Vector3d(ijk[0] + 0.5, ijk[1] + 0.5, ijk[2] + 0.5);
  }
  /// Cell containing point p (base frame), if inside the grid.
  [[nodiscard]] std::optional<int64_t> CellOf(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d u = (p - origin) / cell;
    const int i = static_cast<int>(std::floor(u.x()));
    const int j = static_cast<int>(std::floor(u.y()));
    const int k = static_cast<int>(std::floor(u.z()));
    if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2])
      return std::nullopt;
    return Flat(i, j, k);
  }
  /// Radius of the ball circumscribing a cell: sqrt(3) a / 2.
  [[nodiscard]] double CircumRadius() const { return std::sqrt(3.0) * cell / 2; }
  bool operator==(const WorkspaceGrid& o) const {
    return origin == o.origin && cell == o.cell && dims == o.dims;
  }
};

}  // namespace ilot::grid
