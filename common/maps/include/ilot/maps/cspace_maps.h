// C-space distance maps and the planning grid built from them, shared by the online replanner
// (common/replan) and the offline pipeline (common/scene): from the obstacle and human C-grids of
// one C-space update, D (to obstacles and joint limits), D_human and D_adapt =
// min(D, D_human / k_h) with their projection maps (THESIS-DIGEST.md §3-§4), plus the grid
// helpers both need (periods, densification, nearest clear cell). No LUT, no FCL, no OpenCV.
//
//   auto maps = EmptyMaps(robot);                       // sized for the robot's C-space
//   UpdateMaps(obstacle, human, /*k_h=*/1.5F, *maps);    // after every C-space update
//   planner.Plan(maps->grid, request);                 // planning::Planner
//
// Units: joint values in rad (m for prismatic); D in C-cells. Plain functions; a CSpaceMaps is
// written by one thread at a time.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/planning/cspace_grid.h"
#include "ilot/robot/robot_model.h"
#include "ilot/trajectory/trajectory.h"

namespace ilot::maps {

/// Distance maps of one C-space update and the planning grid built from them.
struct CSpaceMaps {
  /// occupancy = obstacle | human, distance = D_adapt, nearest = the projection map of D_adapt
  /// (P where D <= D_human / k_h, else P_human).
  planning::CSpaceGrid grid;
  std::vector<float> dist_obstacle, dist_human;
  std::vector<int32_t> nearest_obstacle, nearest_human;
  /// Joint limits as walls: 1 on the outermost cell of every non-periodic axis. They count in D
  /// (the skeleton and the speed modulation keep away from the limits) but not in occupancy.
  std::vector<uint8_t> walls, with_walls;
};

/// The planning grid of a robot: topology (dims, periodic axes), origin (centre of cell 0) and
/// resolution per axis, maps sized but empty of obstacles (D = +inf).
absl::StatusOr<CSpaceMaps> EmptyMaps(const robot::RobotModel& robot);
/// Recomputes every map of `maps` from the obstacle and human C-space grids (uint8, != 0 set).
absl::Status UpdateMaps(std::span<const uint8_t> obstacle, std::span<const uint8_t> human,
                        float k_h, CSpaceMaps& maps, int threads = 1);
/// 2 pi on periodic axes, 0 elsewhere (trajectory::Parametrize's `period`).
std::vector<double> Periods(const robot::RobotModel& robot);
/// Inserts points so that no step moves more than `max_cells` cells along any axis (short way
/// round on periodic axes; positions stay unwrapped).
trajectory::Path Densify(const planning::CSpaceGrid& grid, const trajectory::Path& path,
                         double max_cells);

/// The cell nearest to `cell` (breadth-first over axis neighbours, periodic axes wrap) whose D
/// exceeds min_d; `cell` itself if it qualifies, -1 if none does.
int64_t NearestClearCell(const planning::CSpaceGrid& grid, int64_t cell, double min_d);

}  // namespace ilot::maps
