// The workspace grid: cubic cells, axis-aligned in the robot base frame 0, robot-centred as in
// the thesis. The one grid type of the tree: the LUT's grid, the perception grid, the scenario's
// and robot files' grids and the wire's ilot.v1.WorkspaceGrid (services/rpc grid_convert.h).
// Cell (i, j, k) spans origin_0 + [i, i+1) * cell_m along x (j along y, k along z); the flat
// index is i + nx * (j + ny * k) (x fastest), with dims = {nx, ny, nz}.
//   ilot::grid::WorkspaceGrid g = ilot::grid::WorkspaceGrid::Thesis({-1.0125, -1.0125, -0.6625});
//   Eigen::Vector3d c_0 = g.Center(g.Flat(40, 40, 30));
#pragma once
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ilot::grid {

/// Limits every reader of a grid (files, flags, the wire) enforces.
inline constexpr int kMaxCellsPerAxis = 1024;
inline constexpr int64_t kMaxCells = 64'000'000;
/// Cell sizes and origins a grid may have (m): finer cells crash OctoMap and the renderer.
inline constexpr double kMinCellM = 0.001;
inline constexpr double kMaxCellM = 1.0;
inline constexpr double kMaxOriginM = 100;

struct WorkspaceGrid {
  Eigen::Vector3d origin_0 = Eigen::Vector3d::Zero();  ///< min corner of cell (0,0,0), frame 0, m
  double cell_m = 0.025;                               ///< cell edge, metres
  std::array<int, 3> dims{0, 0, 0};                    ///< {nx, ny, nz}

  /// The thesis Baxter grid: 81 x 81 x 61 cells of 2.5 cm with its min corner at origin_0.
  [[nodiscard]] static WorkspaceGrid Thesis(const Eigen::Vector3d& origin_0) {
    return {origin_0, 0.025, {81, 81, 61}};
  }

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
    return origin_0 + cell_m * Eigen::Vector3d(ijk[0] + 0.5, ijk[1] + 0.5, ijk[2] + 0.5);
  }
  /// Cell containing the point p_0 (base frame), if inside the grid.
  [[nodiscard]] std::optional<int64_t> CellOf(const Eigen::Vector3d& p_0) const {
    const Eigen::Vector3d u = (p_0 - origin_0) / cell_m;
    const int i = static_cast<int>(std::floor(u.x()));
    const int j = static_cast<int>(std::floor(u.y()));
    const int k = static_cast<int>(std::floor(u.z()));
    if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2])
      return std::nullopt;
    return Flat(i, j, k);
  }
  /// Radius of the ball circumscribing a cell: sqrt(3) a / 2.
  [[nodiscard]] double CircumRadius() const { return std::sqrt(3.0) * cell_m / 2; }
  bool operator==(const WorkspaceGrid& o) const {
    return origin_0 == o.origin_0 && cell_m == o.cell_m && dims == o.dims;
  }
};

/// OK when the origin is finite (each |coordinate| <= kMaxOriginM), cell_m is in [kMinCellM,
/// kMaxCellM] and every dim is in 1..kMaxCellsPerAxis with at most kMaxCells cells;
/// InvalidArgument naming the problem otherwise.
absl::Status Validate(const WorkspaceGrid& g);
/// Parses the command-line form "ox,oy,oz,cell,nx,ny,nz" (metres, cells), validated.
absl::StatusOr<WorkspaceGrid> ParseGrid(const std::string& spec);
/// The form ParseGrid reads, exact (%.17g).
std::string FormatGrid(const WorkspaceGrid& g);

}  // namespace ilot::grid
