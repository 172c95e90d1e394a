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

}  // namespace ilot::cspace
