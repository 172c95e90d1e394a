// The safety policy table, row by row, with perception's own label values.
#include "ilot/cspace/label_policy.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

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

// A delta's cells as the wire gives them: mapped through the policy, or refused whole with the
// entry named.
TEST(LabelPolicy, ProjectionCellsMapsADeltaOrNamesTheBadEntry) {
  const std::vector<uint32_t> cells = {3, 7};
  const std::string labels = {static_cast<char>(perception::CellLabel::kHuman),
                              static_cast<char>(perception::CellLabel::kRobot)};
  auto ok = ProjectionCells(cells, labels, 8);
  ASSERT_TRUE(ok.ok()) << ok.status();
  ASSERT_EQ(ok->size(), 2U);
  EXPECT_EQ((*ok)[0].cell, 3);
  EXPECT_EQ((*ok)[0].label, Label::kHuman);
  EXPECT_EQ((*ok)[1].cell, 7);
  EXPECT_EQ((*ok)[1].label, Label::kFree);
  auto names = [](const absl::StatusOr<std::vector<LabelledCell>>& r) {
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(r.status().message());
  };
  EXPECT_NE(names(ProjectionCells(cells, labels.substr(0, 1), 8)).find("labels has 1 bytes"),
            std::string::npos);
  EXPECT_NE(names(ProjectionCells(cells, labels, 7)).find("cells[1] = 7"), std::string::npos);
  EXPECT_NE(names(ProjectionCells(cells, std::string{labels[0], '\x09'}, 8)).find("labels[1]"),
            std::string::npos);
}

}  // namespace
}  // namespace ilot::cspace
