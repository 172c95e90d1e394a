// Pictures of a C-space for humans: obstacles, human C-cells, free space shaded by D, the
// delta-medial axis, a path, start and goal, written as PNG (OpenCV). A 2-D C-space is drawn
// directly (axis 0 to the right, axis 1 up); 3-D to 6-D ones as a row of (axis 0, axis 1) slices
// at the other coordinates of the start, of points along the path and of the goal.
//
//   RenderCSpacePng({.grid = &maps.grid, .obstacle = obs, .human = hum, .skeleton = skel,
//                    .path = result.cells, .start = s, .goal = g, .title = "skeleton"}, "c.png");
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "ilot/planning/cspace_grid.h"

namespace ilot::scene {

struct RenderInput {
  const planning::CSpaceGrid* grid = nullptr;  ///< topology, D
  std::span<const uint8_t> obstacle{};         ///< optional (else grid->occupancy)
  std::span<const uint8_t> human{};            ///< optional
  std::span<const uint8_t> skeleton{};         ///< optional, 1 = skeleton
  std::vector<int64_t> path{};                 ///< cells, start first
  int64_t start = -1, goal = -1;
  std::string title{};
  int max_slices = 6;  ///< N-D: at most this many slices
};

/// @returns InvalidArgument on mismatched sizes, Internal when the file cannot be written.
absl::Status RenderCSpacePng(const RenderInput& input, const std::string& path);

}  // namespace ilot::scene
