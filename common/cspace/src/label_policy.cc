#include "ilot/cspace/label_policy.h"

#include <array>

#include "absl/strings/str_cat.h"

namespace ilot::cspace {
namespace {

// Indexed by the perception label code; see the header for the rationale of every row.
constexpr std::array<Label, 6> kPolicy = {
    Label::kObstacle,  // 0 unknown: might hide anything
    Label::kFree,      // 1 free
    Label::kFree,      // 2 robot: the robot's own bodies
    Label::kObstacle,  // 3 background: static cell structure
    Label::kHuman,     // 4 human
    Label::kObstacle,  // 5 obstacle
};

}  // namespace

absl::StatusOr<Label> ProjectionLabel(uint8_t perception_label) {
  if (perception_label >= kPolicy.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown cell label ", static_cast<int>(perception_label)));
  }
  return kPolicy[perception_label];
}

absl::StatusOr<std::vector<LabelledCell>> ProjectionCells(std::span<const uint32_t> cells,
                                                          std::string_view labels,
                                                          int64_t grid_cells) {
  if (labels.size() != cells.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("labels has ", labels.size(), " bytes for ", cells.size(), " cells"));
  }
  std::vector<LabelledCell> out;
  out.reserve(cells.size());
  for (size_t i = 0; i < cells.size(); ++i) {
    if (static_cast<int64_t>(cells[i]) >= grid_cells) {
      return absl::InvalidArgumentError(
          absl::StrCat("cells[", i, "] = ", cells[i], " is outside the grid"));
    }
    auto l = ProjectionLabel(static_cast<uint8_t>(labels[i]));
    if (!l.ok())
      return absl::InvalidArgumentError(absl::StrCat("labels[", i, "]: ", l.status().message()));
    out.push_back({static_cast<int64_t>(cells[i]), *l});
  }
  return out;
}

}  // namespace ilot::cspace
