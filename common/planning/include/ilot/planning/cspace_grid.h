// The C-space grid every planner of ilot::planning works on: topology (dims, periodic axes =
// revolute joints with a full turn, per-axis weights), occupancy, distance map D and projection
// map P, and the affine map between cell coordinates and joint values. Also the path metrics
// shared by all planners (length, minimum and cumulative clearance).
//
//   CSpaceGrid grid{.topology = *GridTopology::Create({20, 19, 36, 16}, {0, 0, 1, 0}),
//                   .occupancy = occ, .distance = d, .nearest = p,
//                   .origin = {-1.70, -2.15, -3.14, -0.05}, .resolution = {0.1745, ...}};
//
// Units: D, lengths and clearances are in weighted cells (the topology's weights); joint values
// are origin[a] + resolution[a] * coordinate[a] (rad or m). Coordinates of a continuous point are
// doubles in cell units (cell centres are integers).
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/skeleton/grid_topology.h"

namespace ilot::planning {

using skeleton::Coord;
using skeleton::GridTopology;
using skeleton::kMaxDims;
/// A continuous point in cell coordinates (entries past the rank are unused).
using CellPoint = std::array<double, kMaxDims>;

struct CSpaceGrid {
  GridTopology topology{};
  std::vector<uint8_t> occupancy{};  ///< != 0: C-obstacle
  std::vector<float> distance{};     ///< D >= 0, 0 on obstacles, +inf if there is no obstacle
  std::vector<int32_t> nearest{};    ///< P: flat index of a nearest obstacle cell, -1 if none
  std::vector<double> origin{};      ///< joint value of coordinate 0 per axis; empty = 0
  std::vector<double> resolution{};  ///< joint value per cell step per axis; empty = 1

  /// @returns InvalidArgument if a map size, origin or resolution does not match the topology.
  [[nodiscard]] absl::Status Validate() const;
  [[nodiscard]] Eigen::VectorXd JointsOf(const CellPoint& u) const;
  [[nodiscard]] Eigen::VectorXd JointsOfCell(int64_t cell) const;
  /// Continuous cell coordinates of joint values (periodic axes wrapped into [0, n)).
  [[nodiscard]] CellPoint CoordsOf(const Eigen::VectorXd& q) const;
  /// Nearest cell of a continuous point; -1 when outside a non-periodic range.
  [[nodiscard]] int64_t CellOf(const CellPoint& u) const;
  [[nodiscard]] int64_t CellAtJoints(const Eigen::VectorXd& q) const { return CellOf(CoordsOf(q)); }
  /// D at the nearest cell of a continuous point (0 outside the grid).
  [[nodiscard]] double DistanceAt(const CellPoint& u) const;
};

struct PathMetrics {
  double length = 0.0;                ///< polyline length, weighted cells
  double min_clearance = 0.0;         ///< min D along the path
  double cumulative_clearance = 0.0;  ///< D_cumul = integral_0^1 D(t) dt, t = arc length / length
};

/// Min D over every cell whose closed box [c - 0.5, c + 0.5] the segment a -> b (minimal image
/// on periodic axes) touches, faces, edges and corners included; a cell outside a non-periodic
/// range counts as D = 0. Stops early, returning a value < stop_below, as soon as a cell is
/// below stop_below. Exact (a voxel traversal that visits every cell around each crossing), so
/// unlike point sampling it never skips a cell whose corner the segment cuts, and every sample
/// of the segment, however it rounds, lies in a visited cell.
double ChordMinDistance(const CSpaceGrid& grid, const CellPoint& a, const CellPoint& b,
                        double stop_below = -1.0);

/// Samples every segment of the polyline (minimal image on periodic axes) every <= 0.25 cell
/// and integrates D by the trapezoid rule over arc length. A single point gives its own D.
PathMetrics EvaluatePath(const CSpaceGrid& grid, std::span<const CellPoint> path);

}  // namespace ilot::planning
