// The safety policy table, row by row, with perception's own label values.
#include "ilot/cspace/label_policy.h"

#include <gtest/gtest.h>

#include "ilot/perception/types.h"

namespace ilot::cspace {
namespace {

Label Of(perception::CellLabel l) {
  auto k = ProjectionLabel(static_cast<uint8_t>(l));
  EXPECT_TRUE(k.ok()) << k.status();
  return k.ok() ? *k : Label::kFree;
}

TEST(LabelPolicy, EveryPerceptionLabel) {
  using perception::CellLabel;
  EXPECT_EQ(Of(CellLabel::kUnknown), Label::kObstacle);  // unseen space may hide anything
  EXPECT_EQ(Of(CellLabel::kBackground), Label::kObstacle);
  EXPECT_EQ(Of(CellLabel::kObstacle), Label::kObstacle);
  EXPECT_EQ(Of(CellLabel::kHuman), Label::kHuman);
  EXPECT_EQ(Of(CellLabel::kFree), Label::kFree);
  EXPECT_EQ(Of(CellLabel::kRobot), Label::kFree);  // the robot must not block itself
}

TEST(LabelPolicy, RefusesUnknownCodes) {
  for (int code = 6; code < 256; ++code) {
    const auto k = ProjectionLabel(static_cast<uint8_t>(code));
    EXPECT_EQ(k.status().code(), absl::StatusCode::kInvalidArgument) << code;
  }
}

}  // namespace
}  // namespace ilot::cspace
