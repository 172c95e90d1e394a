// Safety policy: how a perceived workspace cell counts in the C-space projection
// (THESIS-DIGEST.md §2). Whatever could hide or be an obstacle blocks the robot:
//   unknown, background, obstacle -> C-obstacle (Label::kObstacle)
//   human                         -> human C-obstacle (Label::kHuman: kept apart for D_human and
//                                    D_adapt; the planner's collision test takes both)
//   free, robot                   -> free (the robot's own cells must not block it)
// Changing a row of this table changes what the robot may collide with: it is reviewed as a
// safety change, and label_policy_test pins every row.
// What reaches this table as unknown is perception's (semantic_grid.h): cells of the robot's own
// C-space volume at its current C-cell that nobody sees (the arm's shadow) are labelled robot
// there, and a cell hidden in part by the robot alone is not "partly hidden" for that camera;
// everything else nobody sees stays unknown, a C-obstacle.
//
//   absl::StatusOr<Label> k = ProjectionLabel(wire_label);  // InvalidArgument for a bad code
#pragma once
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/cspace/cspace_projection.h"

namespace ilot::cspace {

/// The projection class of a perception cell label, given by its code: the value of
/// perception::CellLabel and of the wire's v1::CellLabel (0 unknown, 1 free, 2 robot,
/// 3 background, 4 human, 5 obstacle). @returns InvalidArgument for any other code.
absl::StatusOr<Label> ProjectionLabel(uint8_t perception_label);

/// The cells of a grid delta as the wire gives them (flat indices, one label code byte each) in
/// projection classes. @returns InvalidArgument naming the entry when the counts differ
/// ("labels has N bytes for M cells"), a cell is >= grid_cells ("cells[i] = c is outside the
/// grid") or a code is unknown ("labels[i]: ..."); nothing is returned then.
absl::StatusOr<std::vector<LabelledCell>> ProjectionCells(std::span<const uint32_t> cells,
                                                          std::string_view labels,
                                                          int64_t grid_cells);

}  // namespace ilot::cspace
