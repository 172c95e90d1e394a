// The distance from any point to the nearest human-labelled cell of the semantic grid, kept from
// perception's grid deltas: a human mask updated cell by cell and the exact 3-D Euclidean
// distance transform of it (ilot::edt), recomputed only when the human cells changed.
//   HumanField field(grid);
//   field.Apply(cells, labels, /*snapshot=*/false);     // perception's GridDelta
//   HumanField::Nearest n = field.Query(p_0);           // n.distance_m: a lower bound
// Query is conservative: from a point p in cell c (the nearest grid cell when p is outside the
// grid), the nearest human cell centre h is at least d(c) - |p - centre(c)| away (triangle
// inequality, d(c) the EDT at c), and a cell's surface is at most half its diagonal nearer than
// its centre; both are subtracted. Not thread-safe.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "ilot/grid/workspace_grid.h"

namespace ilot::risk {

class HumanField {
 public:
  explicit HumanField(grid::WorkspaceGrid grid);

  /// Applies label codes (perception::CellLabel / v1::CellLabel values) to flat cells;
  /// `snapshot`: cells not listed are not human. InvalidArgument (nothing applied) for a size
  /// mismatch, a cell out of the grid or an unknown label code.
  absl::Status Apply(std::span<const uint32_t> cells, std::span<const uint8_t> labels,
                     bool snapshot);

  struct Nearest {
    bool any = false;                  ///< there is a human cell
    double distance_m = 0;             ///< lower bound to the nearest human cell's surface, >= 0
    Eigen::Vector3d human_0{0, 0, 0};  ///< centre of the human cell nearest to p's cell
  };
  /// Refreshes the distance transform if the human cells changed since the last query.
  Nearest Query(const Eigen::Vector3d& p_0);

  [[nodiscard]] int human_cells() const { return static_cast<int>(cells_.size()); }
  /// Flat indices of the human cells (unordered).
  [[nodiscard]] const std::vector<uint32_t>& cells() const { return cells_; }
  [[nodiscard]] const grid::WorkspaceGrid& grid() const { return grid_; }

 private:
  void Refresh();
  grid::WorkspaceGrid grid_;
  std::vector<uint8_t> mask_;
  std::vector<int32_t> slot_;  ///< index into cells_, -1 if not human
  std::vector<uint32_t> cells_;
  std::vector<float> dist_;  ///< EDT in cells
  std::vector<int32_t> nearest_;
  bool dirty_ = true;
};

}  // namespace ilot::risk
