// Where the C-obstacle runs of a workspace cell come from: a memory-mapped LUT file (the normal
// case), a CellProjector evaluated on demand and memoised (no LUT on disk: only the cells that are
// ever occupied get projected), or an explicit in-memory table (tests, synthetic sources).
//
//   auto robot_lut = ilot::cspace::RunSource::Open("out/luts/baxter.lut");
//   robot_lut->ForEachRun(cell, [&](uint32_t start, uint32_t len) { ... });
//
// Runs are sorted, non-overlapping ranges of flat C-cell indices (row-major, first planning joint
// outermost, as in ilot/lut/cell_projector.h).
// Threading: ForEachRun of a projector source fills its memo: one thread at a time.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/cell_projector.h"
#include "ilot/lut/lut_file.h"
#include "ilot/robot/robot_model.h"

namespace ilot::cspace {

class RunSource {
 public:
  /// Opens and validates a complete LUT file (see lut::LutFile::Open).
  static absl::StatusOr<RunSource> Open(
      const std::string& path, const std::optional<std::array<uint8_t, 32>>& expected = {});
  /// Wraps an opened LUT. @returns FailedPrecondition for a shard (incomplete LUT).
  static absl::StatusOr<RunSource> FromFile(lut::LutFile file);
  /// Projects cells with a CellProjector the first time they are asked for.
  static RunSource FromProjector(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                                 lut::BodySelection bodies);
  /// Explicit table: runs[cell] for every workspace cell. @returns InvalidArgument when the
  /// table size differs from grid.Cells() or a run leaves the C-space.
  static absl::StatusOr<RunSource> FromRuns(const grid::WorkspaceGrid& grid,
                                            std::vector<int> cspace_dims,
                                            const std::vector<std::vector<lut::Run>>& runs);

  [[nodiscard]] const grid::WorkspaceGrid& grid() const { return grid_; }
  [[nodiscard]] const std::vector<int>& cspace_dims() const { return dims_; }
  [[nodiscard]] uint64_t CSpaceCells() const { return ccells_; }
  /// "file", "projector" or "table".
  [[nodiscard]] const char* kind() const;

  /// Calls fn(start, length) for every run of workspace cell `cell`.
  /// @returns InvalidArgument (fn not called) for a cell outside [0, grid().Cells()).
  template <typename Fn>
  absl::Status ForEachRun(int64_t cell, Fn&& fn) {
    if (cell < 0 || cell >= grid_.Cells()) return OutsideGrid(cell);
    if (file_) {  // a complete LUT (FromFile refuses shards): every grid cell is in it
      file_->ForEachRun(static_cast<uint64_t>(cell), fn);
      return absl::OkStatus();
    }
    const auto c = static_cast<size_t>(cell);
    if (begin_[c] < 0) Memoise(cell);
    for (int64_t i = begin_[c]; i < end_[c]; ++i)
      fn(runs_[static_cast<size_t>(i)].start, runs_[static_cast<size_t>(i)].length);
    return absl::OkStatus();
  }
  /// Runs of `cell` as a vector (tests, tools). @returns InvalidArgument outside the grid.
  [[nodiscard]] absl::StatusOr<std::vector<lut::Run>> Runs(int64_t cell);

 private:
  RunSource() = default;
  void Memoise(int64_t cell);
  [[nodiscard]] absl::Status OutsideGrid(int64_t cell) const;

  grid::WorkspaceGrid grid_;
  std::vector<int> dims_;
  uint64_t ccells_ = 0;
  std::optional<lut::LutFile> file_;
  std::unique_ptr<lut::CellProjector> projector_;
  std::vector<int64_t> begin_, end_;  ///< per workspace cell, into runs_; begin < 0: not yet
  std::vector<lut::Run> runs_;
  std::vector<lut::Run> scratch_;
};

}  // namespace ilot::cspace
