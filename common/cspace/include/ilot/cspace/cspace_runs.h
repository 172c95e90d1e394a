// Run-length codec of a 0/1 C-space grid: the wire form of the cspace service's obstacle and
// human C-grids (CSpaceUpdate.obstacle_runs / human_runs), one codec for the service that
// encodes, the planning service that decodes and the tests that check them.
//
//   std::vector<uint32_t> runs = EncodeRuns(projection.obstacle());  // start, length, ...
//   std::vector<uint8_t> grid(cells);
//   if (absl::Status st = DecodeRuns(runs, grid); !st.ok()) reject(st);  // grid unchanged
//
// A run is a pair (start, length) of flat C-cell indices [start, start + length). Encoded runs
// are maximal, sorted and separated by at least one 0 cell. Decoding accepts any sorted,
// non-overlapping runs of length >= 1 inside the grid (touching runs included) and refuses
// everything else: an odd count, an empty run, a run past the end, a run that starts before the
// previous one ends.
// Library only (no proto); plain functions, reentrant.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ilot::cspace {

/// The runs of non-zero cells of `grid`, as start, length, start, length, ...
/// @returns InvalidArgument for a grid of more than 2^32 - 1 cells (runs are uint32 on the wire).
absl::StatusOr<std::vector<uint32_t>> EncodeRuns(std::span<const uint8_t> grid);

/// Writes 1 on the cells of `runs`, 0 elsewhere, into `grid` (its size is the C-space's cell
/// count). @returns InvalidArgument naming the first bad run (index, start, length) for an odd
/// count, an empty run, a run past grid.size(), or an unsorted / overlapping run; `grid` is then
/// left unchanged.
absl::Status DecodeRuns(std::span<const uint32_t> runs, std::span<uint8_t> grid);

}  // namespace ilot::cspace
