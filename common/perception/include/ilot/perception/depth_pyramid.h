// Min/max depth pyramid of one depth image, read through 2x2 windows so that the min and max
// depth over any pixel footprint is one O(1) lookup (digest §2, cell-centric projection).
//   MinMaxPyramid pyr(640, 480);
//   pyr.Build(depth.data());
//   auto [level, x0, y0] = pyr.WindowFor(u_lo, u_hi, v_lo, v_hi);
//   MinMax mm = pyr.window(level, x0, y0);   // covers pixels [u_lo, u_hi] x [v_lo, v_hi]
#pragma once
#include <cstdint>
#include <vector>

namespace ilot::perception {

/// Depth range over a set of pixels; min = +inf, max = -inf when no pixel had a return.
struct MinMax {
  float min_m;
  float max_m;
};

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
  /// flagged in `used_levels` (bit L) get their windows computed; 0 = all.
  void Build(const float* depth_m, std::uint32_t used_levels = 0);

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
  /// Whether some pixel of [u_lo, u_hi] x [v_lo, v_hi] (inclusive, inside the image) has a
  /// depth in [lo_m, hi_m]; exact, skips 4x4 blocks whose range misses the interval.
  bool AnyInRange(const float* depth_m, int u_lo, int u_hi, int v_lo, int v_hi, float lo_m,
                  float hi_m) const;
  const std::vector<Level>& levels() const { return levels_; }

 private:
  int width_, height_;
  std::vector<Level> levels_;
  std::vector<MinMax> mip_;      // per level texel min/max, same layout as windows_
  std::vector<MinMax> windows_;  // per level 2x2-window min/max
};

}  // namespace ilot::perception
