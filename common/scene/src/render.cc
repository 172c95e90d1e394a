#include "ilot/scene/render.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace ilot::scene {
namespace {

using planning::Coord;

/// Draws the (axis 0, axis 1) slice through `fixed` (other coordinates) into `img` at `scale`.
void DrawSlice(const RenderInput& in, const Coord& fixed, int scale, cv::Mat& img) {
  const auto& t = in.grid->topology;
  const int n0 = t.Dim(0), n1 = t.Rank() > 1 ? t.Dim(1) : 1;
  float dmax = 1;
  for (float d : in.grid->distance) {
    if (std::isfinite(d)) dmax = std::max(dmax, d);
  }
  std::span<const uint8_t> obs =
      in.obstacle.empty() ? std::span<const uint8_t>(in.grid->occupancy) : in.obstacle;
  auto pixel = [&](int i, int j) {
    return cv::Point(i * scale + scale / 2, (n1 - 1 - j) * scale + scale / 2);
  };
  for (int i = 0; i < n0; ++i) {
    for (int j = 0; j < n1; ++j) {
      Coord c = fixed;
      c[0] = i;
      if (t.Rank() > 1) c[1] = j;
      const int64_t f = t.Index(c);
      cv::Scalar colour;
      if (!in.human.empty() && in.human[f]) {
        colour = {60, 60, 220};
      } else if (obs[f]) {
        colour = {40, 40, 40};
      } else if (!in.skeleton.empty() && in.skeleton[f]) {
        colour = {200, 90, 20};
      } else {
        const float d = in.grid->distance[f];
        const double s =
            std::isfinite(d) ? std::min(1.0, std::sqrt(static_cast<double>(d / dmax))) : 1.0;
        const double v = 150 + 105 * s;
        colour = {v, v, v};
      }
      cv::rectangle(img, cv::Rect(i * scale, (n1 - 1 - j) * scale, scale, scale), colour,
                    cv::FILLED);
    }
  }
  // Path: projected into every slice (light), its cells in this slice (strong).
  for (size_t k = 0; k + 1 < in.path.size(); ++k) {
    const Coord a = t.Coords(in.path[k]), b = t.Coords(in.path[k + 1]);
    const int b1 = t.Rank() > 1 ? b[1] : 0, a1 = t.Rank() > 1 ? a[1] : 0;
    if (std::abs(a[0] - b[0]) > 1 || std::abs(a1 - b1) > 1) continue;  // wrap-around step
    bool in_slice = true;
    for (int ax = 2; ax < t.Rank(); ++ax) in_slice = in_slice && a[ax] == fixed[ax];
    cv::line(img, pixel(a[0], a1), pixel(b[0], b1),
             in_slice ? cv::Scalar(30, 170, 30) : cv::Scalar(150, 220, 150), std::max(1, scale / 2),
             cv::LINE_AA);
  }
  auto mark = [&](int64_t cell, const cv::Scalar& colour) {
    if (cell < 0) return;
    const Coord c = t.Coords(cell);
    cv::circle(img, pixel(c[0], t.Rank() > 1 ? c[1] : 0), std::max(3, scale * 2), colour,
               cv::FILLED, cv::LINE_AA);
  };
  mark(in.start, {0, 160, 0});
  mark(in.goal, {0, 0, 200});
}

}  // namespace

absl::Status RenderCSpacePng(const RenderInput& in, const std::string& path) {
  if (in.grid == nullptr) return absl::InvalidArgumentError("no grid to draw");
  const auto& t = in.grid->topology;
  const auto n = static_cast<size_t>(t.Cells());
  if (in.grid->distance.size() != n || (!in.obstacle.empty() && in.obstacle.size() != n) ||
      (!in.human.empty() && in.human.size() != n) ||
      (!in.skeleton.empty() && in.skeleton.size() != n)) {
    return absl::InvalidArgumentError("render: map sizes differ from the grid");
  }
  const int n0 = t.Dim(0), n1 = t.Rank() > 1 ? t.Dim(1) : 1;
  // Slices: the other coordinates of the start, of evenly spaced path cells, of the goal.
  std::vector<Coord> slices;
  auto add = [&](int64_t cell) {
    if (cell < 0) return;
    Coord c = t.Coords(cell);
    c[0] = 0;
    c[1] = 0;
    if (std::find(slices.begin(), slices.end(), c) == slices.end()) slices.push_back(c);
  };
  if (t.Rank() <= 2) {
    slices.push_back(Coord{});
  } else {
    add(in.start);
    const int inner = std::max(0, in.max_slices - 2);
    for (int k = 1; k <= inner && !in.path.empty(); ++k) {
      add(in.path[static_cast<size_t>(k * (in.path.size() - 1) / static_cast<size_t>(inner + 1))]);
    }
    add(in.goal);
    if (slices.empty()) slices.push_back(Coord{});
    if (static_cast<int>(slices.size()) > in.max_slices)
      slices.resize(static_cast<size_t>(in.max_slices));
  }
  const int target = t.Rank() <= 2 ? 640 : 300;
  const int scale = std::max(2, target / std::max(n0, n1));
  const int header = 28, label = t.Rank() > 2 ? 18 : 0, gap = 8;
  const int w = n0 * scale, h = n1 * scale;
  cv::Mat img(header + label + h, static_cast<int>(slices.size()) * (w + gap) - gap, CV_8UC3,
              cv::Scalar(255, 255, 255));
  for (size_t s = 0; s < slices.size(); ++s) {
    cv::Mat tile = img(cv::Rect(static_cast<int>(s) * (w + gap), header + label, w, h));
    DrawSlice(in, slices[s], scale, tile);
    if (t.Rank() > 2) {
      std::string l = "slice";
      for (int ax = 2; ax < t.Rank(); ++ax) absl::StrAppend(&l, " a", ax, "=", slices[s][ax]);
      cv::putText(img, l, cv::Point(static_cast<int>(s) * (w + gap) + 2, header + 13),
                  cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
  }
  cv::putText(img, in.title, cv::Point(4, 19), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
  }
  try {
    if (!cv::imwrite(path, img))
      return absl::InternalError(absl::StrCat(path, ": cannot write PNG"));
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat(path, ": ", e.what()));
  }
  return absl::OkStatus();
}

}  // namespace ilot::scene
