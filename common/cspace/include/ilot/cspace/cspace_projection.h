// Projection of the labelled workspace grid into the robot's C-space (THESIS-DIGEST.md §3 end):
// per C-cell, one counter of occupied obstacle cells and one of human cells whose C-obstacle
// (a LUT entry) contains it; a C-cell is an obstacle (human) C-cell while its counter is > 0.
// Sources: the robot's LUT, plus optional part LUTs (tools, grasped objects; built with
// `--bodies parts`) that can be switched on and off at run time.
//
//   auto dut = CSpaceProjection::Create(std::make_shared<RunSource>(*RunSource::Open(path)));
//   dut->Rebuild(occupied);                              // or Apply(delta) / ApplyLabels(grid)
//   std::span<const uint32_t> changed = dut->Publish();  // C-cells whose state changed
//   use(dut->obstacle(), dut->human());                  // uint8 grids, 1 = occupied
//
// Cost: an update walks only the runs of the cells that changed (contiguous increment loops);
// change tracking is paid only where a counter crosses 0 <-> 1. Counters are uint16; the rare
// counter that would pass 65535 keeps its excess in a side table (exact, never saturates), and the
// per-element overflow check is compiled out while occupied cells x sources <= 65535.
// Threading: one instance per thread (it owns mutable counters and its sources' memos).
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/cspace/run_source.h"

namespace ilot::cspace {

/// Workspace cell label as the projection sees it.
enum class Label : uint8_t { kFree = 0, kObstacle = 1, kHuman = 2 };

/// A workspace cell (flat index of the LUT's grid) and its new label.
struct LabelledCell {
  int64_t cell = 0;
  Label label = Label::kFree;
};

/// Work done by the updates since the last Publish().
struct UpdateStats {
  int64_t cells_changed = 0;  ///< workspace cells whose label changed
  int64_t runs = 0;           ///< runs walked
  int64_t increments = 0;     ///< counter updates (sum of run lengths)
};

class CSpaceProjection {
 public:
  /// The robot's own source (always on). @returns InvalidArgument on a null source.
  static absl::StatusOr<CSpaceProjection> Create(std::shared_ptr<RunSource> robot);

  /// Adds a part source; when enabled, its runs count for every occupied cell at once.
  /// @returns the part id, or InvalidArgument when its grid or C-space differs from the robot's.
  absl::StatusOr<int> AddPart(std::shared_ptr<RunSource> part, bool enabled);
  /// Switches a part on (adds its runs for every currently occupied cell) or off (removes them).
  absl::Status SetPartEnabled(int part, bool enabled);
  [[nodiscard]] bool PartEnabled(int part) const;
  [[nodiscard]] int parts() const { return static_cast<int>(sources_.size()) - 1; }

  /// Every cell not listed becomes free; listed cells take their label (the last one wins).
  /// @returns InvalidArgument (nothing changed) on a cell outside the grid or a bad label.
  absl::Status Rebuild(std::span<const LabelledCell> occupied);
  /// Sets the listed cells to their new label (kFree = freed); unchanged labels cost nothing.
  /// @returns InvalidArgument (nothing changed) on a cell outside the grid or a bad label.
  absl::Status Apply(std::span<const LabelledCell> delta);
  /// Takes a whole workspace label grid (one byte per cell, a Label value) and applies the
  /// difference to the current labels. @returns InvalidArgument on a size mismatch or bad label.
  absl::Status ApplyLabels(std::span<const uint8_t> labels);

  /// Keep-out cells (a scenario's human_only zones, voxelised): they count as obstacles whatever
  /// the updates say, except that a human seen there stays human (D_human). Labels set to free
  /// there become obstacle, so every planner avoids the zone with no special case. Replaces the
  /// previous set; a cell that leaves it keeps its label until an update names it.
  /// @returns InvalidArgument (nothing changed) on a cell outside the grid.
  absl::Status SetKeepOut(std::span<const uint32_t> cells);
  [[nodiscard]] bool KeepOut(int64_t cell) const {
    return !keep_out_.empty() && keep_out_[static_cast<size_t>(cell)] != 0;
  }

  /// Brings obstacle() and human() up to date and returns the C-cells (sorted) whose obstacle or
  /// human bit differs from the previous Publish() (from all-free before the first one). The span
  /// is valid until the next call of a non-const method.
  std::span<const uint32_t> Publish();

  /// 1 where the obstacle (human) counter was > 0 at the last Publish(); C order, C-space dims.
  [[nodiscard]] std::span<const uint8_t> obstacle() const { return obstacle_out_; }
  [[nodiscard]] std::span<const uint8_t> human() const { return human_out_; }
  /// Exact counters of C-cell c (current, including any excess over 65535).
  /// @returns InvalidArgument for c >= CSpaceCells().
  [[nodiscard]] absl::StatusOr<uint32_t> ObstacleCount(uint32_t c) const;
  [[nodiscard]] absl::StatusOr<uint32_t> HumanCount(uint32_t c) const;
  /// Current workspace labels (Label values).
  [[nodiscard]] std::span<const uint8_t> labels() const { return labels_; }
  [[nodiscard]] int64_t OccupiedCells(Label label) const;
  [[nodiscard]] const grid::WorkspaceGrid& grid() const { return sources_[0].source->grid(); }
  [[nodiscard]] const std::vector<int>& cspace_dims() const {
    return sources_[0].source->cspace_dims();
  }
  [[nodiscard]] uint64_t CSpaceCells() const { return ccells_; }
  /// Work of the updates since the last Publish() (reset by Publish).
  [[nodiscard]] const UpdateStats& pending_stats() const { return stats_; }
  /// Work of the updates published by the last Publish().
  [[nodiscard]] const UpdateStats& last_stats() const { return last_stats_; }

 private:
  struct Source {
    std::shared_ptr<RunSource> source;
    bool enabled = true;
  };
  struct Counters {
    std::vector<uint16_t> count;
    std::unordered_map<uint32_t, uint32_t> excess;  ///< counts above 65535, minus 65535
  };
  explicit CSpaceProjection(std::shared_ptr<RunSource> robot);
  [[nodiscard]] absl::StatusOr<uint32_t> Count(const Counters& k, uint32_t c) const;
  absl::Status Check(std::span<const LabelledCell> cells) const;
  void SetLabel(int64_t cell, Label label);
  /// Adds (dir = +1) or removes (-1) the runs of `cell` in source `s` to/from counters `k`.
  void Walk(size_t s, int64_t cell, Label k, int dir);
  [[nodiscard]] Counters& CountersOf(Label k) { return k == Label::kHuman ? human_ : obstacle_; }
  [[nodiscard]] bool NeedsCheck(Label k) const;
  void Touch(uint32_t c) {
    if (!touched_mark_[c]) {
      touched_mark_[c] = 1;
      touched_.push_back(c);
    }
  }

  std::vector<Source> sources_;
  uint64_t ccells_ = 0;
  std::vector<uint8_t> labels_;
  std::vector<uint8_t> keep_out_;  ///< 1 = keep-out cell; empty = none
  std::array<int64_t, 3> occupied_{0, 0, 0};
  Counters obstacle_, human_;
  std::vector<uint8_t> obstacle_out_, human_out_;
  std::vector<uint32_t> touched_;
  std::vector<uint8_t> touched_mark_;
  bool full_compare_ = false;
  std::vector<uint32_t> changed_;
  UpdateStats stats_{}, last_stats_{};
};

}  // namespace ilot::cspace
