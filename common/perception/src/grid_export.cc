#include "ilot/perception/grid_export.h"

#include <octomap/ColorOcTree.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace ilot::perception {

cv::Vec3b LabelColourBgr(CellLabel label) {
  switch (label) {
    case CellLabel::kUnknown:
      return {70, 70, 70};
    case CellLabel::kFree:
      return {225, 225, 225};
    case CellLabel::kRobot:
      return {220, 120, 30};  // blue
    case CellLabel::kBackground:
      return {110, 150, 110};  // grey-green
    case CellLabel::kHuman:
      return {40, 200, 250};  // yellow-orange
    case CellLabel::kObstacle:
      return {40, 40, 220};  // red
  }
  return {0, 0, 0};
}

absl::Status WriteColorOcTree(const SemanticGrid& grid, const std::string& path,
                              bool use_cell_colour) {
  const grid::WorkspaceGrid& s = grid.spec();
  octomap::ColorOcTree tree(s.cell_m);
  for (std::uint32_t c = 0; c < s.Cells(); ++c) {
    const CellLabel l = grid.label(c);
    if (l == CellLabel::kFree || l == CellLabel::kUnknown) continue;
    const Eigen::Vector3d p = s.Center(c);
    const octomap::point3d pt(static_cast<float>(p.x()), static_cast<float>(p.y()),
                              static_cast<float>(p.z()));
    tree.updateNode(pt, true);
    if (use_cell_colour) {
      const Rgb8 rgb = grid.colour(c);
      tree.setNodeColor(pt.x(), pt.y(), pt.z(), rgb.r, rgb.g, rgb.b);
    } else {
      const cv::Vec3b bgr = LabelColourBgr(l);
      tree.setNodeColor(pt.x(), pt.y(), pt.z(), bgr[2], bgr[1], bgr[0]);
    }
  }
  tree.updateInnerOccupancy();
  if (!tree.write(path)) return absl::InternalError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

cv::Mat RenderTopView(const SemanticGrid& grid, int scale) {
  const grid::WorkspaceGrid& s = grid.spec();
  cv::Mat img(s.dims[1], s.dims[0], CV_8UC3);
  for (int j = 0; j < s.dims[1]; ++j) {
    for (int i = 0; i < s.dims[0]; ++i) {
      cv::Vec3b out = LabelColourBgr(CellLabel::kUnknown);
      bool any_free = false;
      for (int k = s.dims[2] - 1; k >= 0; --k) {
        const CellLabel l = grid.label(s.Flat(i, j, k));
        if (l == CellLabel::kFree) {
          any_free = true;
          continue;
        }
        if (l == CellLabel::kUnknown) continue;
        const double shade = 0.45 + 0.55 * static_cast<double>(k + 1) / s.dims[2];
        const cv::Vec3b c = LabelColourBgr(l);
        out = cv::Vec3b(static_cast<std::uint8_t>(c[0] * shade),
                        static_cast<std::uint8_t>(c[1] * shade),
                        static_cast<std::uint8_t>(c[2] * shade));
        any_free = false;
        break;
      }
      if (any_free) out = LabelColourBgr(CellLabel::kFree);
      img.at<cv::Vec3b>(s.dims[1] - 1 - j, i) = out;
    }
  }
  cv::Mat big;
  cv::resize(img, big, cv::Size(), scale, scale, cv::INTER_NEAREST);
  return big;
}

cv::Mat RenderSlices(const SemanticGrid& grid, const std::vector<int>& ks, int scale) {
  const grid::WorkspaceGrid& s = grid.spec();
  const int w = s.dims[0] * scale, h = s.dims[1] * scale;
  cv::Mat out(h, static_cast<int>(ks.size()) * (w + 1), CV_8UC3, cv::Scalar(0, 0, 0));
  for (std::size_t n = 0; n < ks.size(); ++n) {
    const int k = std::clamp(ks[n], 0, s.dims[2] - 1);
    cv::Mat img(s.dims[1], s.dims[0], CV_8UC3);
    for (int j = 0; j < s.dims[1]; ++j) {
      for (int i = 0; i < s.dims[0]; ++i) {
        img.at<cv::Vec3b>(s.dims[1] - 1 - j, i) = LabelColourBgr(grid.label(s.Flat(i, j, k)));
      }
    }
    cv::Mat big;
    cv::resize(img, big, cv::Size(), scale, scale, cv::INTER_NEAREST);
    big.copyTo(out(cv::Rect(static_cast<int>(n) * (w + 1), 0, w, h)));
  }
  return out;
}

absl::Status WritePng(const cv::Mat& image, const std::string& path) {
  try {
    if (!cv::imwrite(path, image)) return absl::InternalError(absl::StrCat("cannot write ", path));
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("cannot write ", path, ": ", e.what()));
  }
  return absl::OkStatus();
}

}  // namespace ilot::perception
