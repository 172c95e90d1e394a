#include "ilot/risk/human_field.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "ilot/edt/edt.h"

namespace ilot::risk {
namespace {

constexpr uint8_t kHumanLabel = 4;  // perception::CellLabel::kHuman, v1::CELL_LABEL_HUMAN
constexpr uint8_t kMaxLabel = 5;

}  // namespace

HumanField::HumanField(grid::WorkspaceGrid grid)
    : grid_(grid),
      mask_(static_cast<std::size_t>(grid.Cells()), 0),
      slot_(static_cast<std::size_t>(grid.Cells()), -1) {}

absl::Status HumanField::Apply(std::span<const uint32_t> cells, std::span<const uint8_t> labels,
                               bool snapshot) {
  if (cells.size() != labels.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("labels: ", labels.size(), " for ", cells.size(), " cells"));
  }
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (cells[i] >= mask_.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("cells[", i, "]: ", cells[i], " outside the grid of ", mask_.size()));
    }
    if (labels[i] > kMaxLabel) {
      return absl::InvalidArgumentError(
          absl::StrCat("labels[", i, "]: unknown label code ", labels[i]));
    }
  }
  auto set = [&](uint32_t c, bool human) {
    int32_t& s = slot_[c];
    if (human == (s >= 0)) return;
    dirty_ = true;
    mask_[c] = human ? 1 : 0;
    if (human) {
      s = static_cast<int32_t>(cells_.size());
      cells_.push_back(c);
    } else {  // swap-remove
      const uint32_t last = cells_.back();
      cells_[static_cast<std::size_t>(s)] = last;
      slot_[last] = s;
      cells_.pop_back();
      s = -1;
    }
  };
  if (snapshot) {
    const std::vector<uint32_t> old = cells_;
    for (uint32_t c : old) set(c, false);
  }
  for (std::size_t i = 0; i < cells.size(); ++i) set(cells[i], labels[i] == kHumanLabel);
  return absl::OkStatus();
}

void HumanField::Refresh() {
  dirty_ = false;
  if (cells_.empty()) return;
  const std::size_t n = mask_.size();
  dist_.resize(n);
  nearest_.resize(n);
  const edt::GridShape shape{.dims = {grid_.dims[2], grid_.dims[1], grid_.dims[0]}};
  // The shape is the grid's (validated where the grid entered) and the spans are sized to it.
  const absl::Status st = edt::Distance(shape, mask_, dist_, nearest_);
  if (!st.ok()) std::fill(dist_.begin(), dist_.end(), 0.0F);  // unreachable; fail safe: near
}

HumanField::Nearest HumanField::Query(const Eigen::Vector3d& p_0) {
  if (dirty_) Refresh();
  Nearest out;
  if (cells_.empty()) {
    out.distance_m = std::numeric_limits<double>::infinity();
    return out;
  }
  out.any = true;
  // The grid cell nearest p (p's own cell when inside).
  const Eigen::Vector3d u = (p_0 - grid_.origin_0) / grid_.cell_m;
  int ijk[3];
  for (int a = 0; a < 3; ++a) {
    const double v = std::isfinite(u[a]) ? std::floor(u[a]) : 0.0;
    ijk[a] = static_cast<int>(std::clamp(v, 0.0, static_cast<double>(grid_.dims[a] - 1)));
  }
  const auto c = static_cast<std::size_t>(grid_.Flat(ijk[0], ijk[1], ijk[2]));
  const double d_c = static_cast<double>(dist_[c]) * grid_.cell_m;
  const double off = (p_0 - grid_.Center(static_cast<int64_t>(c))).norm();
  out.distance_m = std::max(0.0, d_c - off - grid_.CircumRadius());
  out.human_0 = grid_.Center(nearest_[c]);
  return out;
}

}  // namespace ilot::risk
