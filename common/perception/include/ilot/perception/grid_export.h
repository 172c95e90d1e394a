// Exports of a SemanticGrid: OctoMap ColorOcTree (.ot, opens in octovis) and PNG renders.
//   WriteColorOcTree(grid, "/tmp/grid.ot");
//   WritePng(RenderTopView(grid), "/tmp/top.png");
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "ilot/perception/semantic_grid.h"

namespace ilot::perception {

/// Display colour of a label (BGR).
cv::Vec3b LabelColourBgr(CellLabel label);

/// Occupied-class cells (obstacle, human, robot, background) as occupied nodes at the grid's
/// resolution, coloured by label (or by the sensed cell colour if use_cell_colour).
absl::Status WriteColorOcTree(const SemanticGrid& grid, const std::string& path,
                              bool use_cell_colour = false);

/// Top view (x to the right, y up): per column the label of the highest non-free, known
/// cell, darkened with depth below the top; free columns light grey, unknown dark grey.
cv::Mat RenderTopView(const SemanticGrid& grid, int scale = 4);
/// Horizontal slices at the given k indices, side by side, with a 1-pixel separator.
cv::Mat RenderSlices(const SemanticGrid& grid, const std::vector<int>& k, int scale = 4);

absl::Status WritePng(const cv::Mat& image, const std::string& path);

}  // namespace ilot::perception
