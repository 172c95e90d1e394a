// Min/max depth pyramid of one depth image, read through 2x2 windows so that the min and max
// depth over any pixel footprint is one O(1) lookup (digest §2, cell-centric projection).
//   MinMaxPyramid pyr(640, 480);
//   pyr.Build(depth.data());
//   auto [level, x0, y0] = pyr.WindowFor(u_lo, u_hi, v_lo, v_hi);
//   MinMax mm = pyr.window(level, x0, y0);   // covers pixels [u_lo, u_hi] x [v_lo, v_hi]
#pragma once
#include <algorithm>
#include <cstdint>
#include <optional>
#include <vector>

namespace ilot::perception {

/// Depth range over a set of pixels; min = +inf, max = -inf when no pixel had a return.
struct MinMax {
  float min_m;
  float max_m;
};
static_assert(sizeof(MinMax) == 2 * sizeof(float), "MinMax arrays are read as float pairs");

class MinMaxPyramid {
 public:
  struct Level {
    int width = 0, height = 0;
    std::size_t offset = 0;  ///< first window of this level in the flat array
  };
  struct WindowRef {
    int level = 0, x0 = 0, y0 = 0;
  };

  MinMaxPyramid(int width, int height);
  /// Rebuilds from a width*height z-depth image (0 or non-finite = no return). Only levels
  /// flagged in `used_levels` (bit L) get their windows computed; 0 = all. The box cover (see
  /// Cover) answers boxes up to 2^(cover_levels) texels of 2x2 pixels a side; 0 = no cover.
  void Build(const float* depth_m, std::uint32_t used_levels = 0, int cover_levels = 4);

  /// Smallest level whose 2x2 window at (x0, y0) covers the pixel box [u_lo, u_hi] x
  /// [v_lo, v_hi] (inclusive, already clamped to the image).
  WindowRef WindowFor(int u_lo, int u_hi, int v_lo, int v_hi) const;
  std::size_t Offset(const WindowRef& w) const {
    return levels_[w.level].offset + static_cast<std::size_t>(w.y0) * levels_[w.level].width + w.x0;
  }
  /// Min/max over level-L texels (x0..x0+1, y0..y0+1), i.e. over pixels
  /// [x0 2^L, (x0 + 2) 2^L) x [y0 2^L, (y0 + 2) 2^L) clipped to the image.
  MinMax window(int level, int x0, int y0) const { return windows_[Offset({level, x0, y0})]; }
  const MinMax* windows() const { return windows_.data(); }
  /// Min/max over the 2^L x 2^L pixels of level-L texel (x, y) (clipped to the image). Level
  /// 0 is only kept when Build's used_levels asks for level-0 windows.
  MinMax texel(int level, int x, int y) const {
    return mip_[levels_[level].offset + static_cast<std::size_t>(y) * levels_[level].width + x];
  }
  /// Min/max over a superset of the pixel box [u_lo, u_hi] x [v_lo, v_hi] (inclusive, inside
  /// the image) in four lookups: the level-1 texels (2x2 pixels) that hold the box, extended on
  /// its shorter axis to a square of 2^k texels (2^k <= the longer side < 2^(k+1)), clipped to
  /// the image; so at most one pixel more on each side of the longer axis. A sparse table over
  /// the level-1 texels (built by Build). nullopt when the box needs k >= cover_levels.
  std::optional<MinMax> Cover(int u_lo, int u_hi, int v_lo, int v_hi) const {
    const int tx0 = u_lo >> 1, tx1 = u_hi >> 1, ty0 = v_lo >> 1, ty1 = v_hi >> 1;
    const unsigned side = static_cast<unsigned>(std::max(tx1 - tx0, ty1 - ty0) + 1);
    const int k = 31 - __builtin_clz(side);  // 2^k <= side < 2^(k+1)
    if (k >= cover_levels_) return std::nullopt;
    const int s = 1 << k;
    const std::size_t w = static_cast<std::size_t>(levels_[1].width);
    const float* mn = cover_min_.data() + cover_stride_ * static_cast<std::size_t>(k);
    const float* mx = cover_max_.data() + cover_stride_ * static_cast<std::size_t>(k);
    const std::size_t xa = static_cast<std::size_t>(tx0);
    const std::size_t xb = static_cast<std::size_t>(std::max(tx0, tx1 - s + 1));
    const std::size_t ya = static_cast<std::size_t>(ty0) * w;
    const std::size_t yb = static_cast<std::size_t>(std::max(ty0, ty1 - s + 1)) * w;
    const float mn0 = mn[ya + xa] < mn[ya + xb] ? mn[ya + xa] : mn[ya + xb];
    const float mn1 = mn[yb + xa] < mn[yb + xb] ? mn[yb + xa] : mn[yb + xb];
    const float mx0 = mx[ya + xa] > mx[ya + xb] ? mx[ya + xa] : mx[ya + xb];
    const float mx1 = mx[yb + xa] > mx[yb + xb] ? mx[yb + xa] : mx[yb + xb];
    return MinMax{mn0 < mn1 ? mn0 : mn1, mx0 > mx1 ? mx0 : mx1};
  }
  /// Whether some pixel of [u_lo, u_hi] x [v_lo, v_hi] (inclusive, inside the image) has a
  /// depth in [lo_m, hi_m]; exact. The box's Cover decides most boxes that hold no such pixel;
  /// a box it leaves is scanned.
  bool AnyInRange(const float* depth_m, int u_lo, int u_hi, int v_lo, int v_hi, float lo_m,
                  float hi_m) const;
  const std::vector<Level>& levels() const { return levels_; }

 private:
  void Level1FromDepth(const float* depth_m);
  void BuildCover(int cover_levels);
  bool ScanInRange(const float* depth_m, int u_lo, int u_hi, int v_lo, int v_hi, float lo_m,
                   float hi_m) const;
  int width_, height_;
  std::vector<Level> levels_;
  std::vector<MinMax> mip_;      // per level texel min/max, same layout as windows_
  std::vector<MinMax> windows_;  // per level 2x2-window min/max
  // Sparse table over the level-1 texels: level k holds, per texel (x, y), the min (max) over
  // texels [x, x + 2^k) x [y, y + 2^k) clipped to the image; structure of arrays.
  int cover_levels_ = 0;
  std::size_t cover_stride_ = 0;  // texels per level
  std::vector<float> cover_min_, cover_max_;
};

}  // namespace ilot::perception
