#include "ilot/perception/depth_pyramid.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace ilot::perception {
namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();

inline float Min(float a, float b) { return a < b ? a : b; }
inline float Max(float a, float b) { return a > b ? a : b; }

inline MinMax Merge(MinMax a, MinMax b) {
  return {a.min_m < b.min_m ? a.min_m : b.min_m, a.max_m > b.max_m ? a.max_m : b.max_m};
}
}  // namespace

MinMaxPyramid::MinMaxPyramid(int width, int height) : width_(width), height_(height) {
  std::size_t offset = 0;
  int w = width, h = height;
  while (true) {
    levels_.push_back({w, h, offset});
    offset += static_cast<std::size_t>(w) * h;
    if (w == 1 && h == 1) break;
    w = (w + 1) / 2;
    h = (h + 1) / 2;
  }
  mip_.resize(offset);
  windows_.resize(offset);
}

void MinMaxPyramid::Build(const float* depth_m, std::uint32_t used_levels, int cover_levels) {
  auto texel0 = [depth_m](std::size_t i) {
    const float d = depth_m[i];
    return (d > 0.0f && d < kInf) ? MinMax{d, d} : MinMax{kInf, -kInf};
  };
  const bool need_level0 = used_levels == 0 || (used_levels & 1u) != 0 || levels_.size() == 1;
  if (need_level0) {
    const std::size_t n = static_cast<std::size_t>(width_) * height_;
    for (std::size_t i = 0; i < n; ++i) mip_[i] = texel0(i);
  }
  std::size_t first = 1;  // first level merged from the one below
  if (!need_level0) {
    Level1FromDepth(depth_m);
    first = 2;
  }
  for (std::size_t l = first; l < levels_.size(); ++l) {
    const Level& src = levels_[l - 1];
    const Level& dst = levels_[l];
    const MinMax* s = mip_.data() + src.offset;
    MinMax* d = mip_.data() + dst.offset;
    for (int y = 0; y < dst.height; ++y) {
      const int y0 = 2 * y, y1 = std::min(2 * y + 1, src.height - 1);
      for (int x = 0; x < dst.width; ++x) {
        const int x0 = 2 * x, x1 = std::min(2 * x + 1, src.width - 1);
        const std::size_t i00 = static_cast<std::size_t>(y0) * src.width + x0;
        const std::size_t i01 = static_cast<std::size_t>(y0) * src.width + x1;
        const std::size_t i10 = static_cast<std::size_t>(y1) * src.width + x0;
        const std::size_t i11 = static_cast<std::size_t>(y1) * src.width + x1;
        d[static_cast<std::size_t>(y) * dst.width + x] =
            Merge(Merge(s[i00], s[i01]), Merge(s[i10], s[i11]));
      }
    }
  }
  BuildCover(levels_.size() > 1 ? cover_levels : 0);
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    if (used_levels != 0 && !(used_levels & (1u << l))) continue;
    const Level& lv = levels_[l];
    const MinMax* s = mip_.data() + lv.offset;
    MinMax* d = windows_.data() + lv.offset;
    for (int y = 0; y < lv.height; ++y) {
      const MinMax* r0 = s + static_cast<std::size_t>(y) * lv.width;
      const MinMax* r1 = s + static_cast<std::size_t>(std::min(y + 1, lv.height - 1)) * lv.width;
      MinMax* out = d + static_cast<std::size_t>(y) * lv.width;
      for (int x = 0; x < lv.width; ++x) {
        const int x1 = std::min(x + 1, lv.width - 1);
        out[x] = Merge(Merge(r0[x], r0[x1]), Merge(r1[x], r1[x1]));
      }
    }
  }
}

void MinMaxPyramid::Level1FromDepth(const float* depth_m) {
  auto texel0 = [depth_m](std::size_t i) {
    const float d = depth_m[i];
    return (d > 0.0f && d < kInf) ? MinMax{d, d} : MinMax{kInf, -kInf};
  };
  const Level& dst = levels_[1];
  MinMax* out = mip_.data() + dst.offset;
  for (int y = 0; y < dst.height; ++y) {
    const float* r0 = depth_m + static_cast<std::size_t>(2 * y) * width_;
    const float* r1 = depth_m + static_cast<std::size_t>(std::min(2 * y + 1, height_ - 1)) * width_;
    MinMax* o = out + static_cast<std::size_t>(y) * dst.width;
    int x = 0;
#if defined(__SSE2__)
    // Four texels (8 pixels of two rows) at a time; _mm_min_ps(a, b) is a < b ? a : b, as
    // Merge, so the values are those of the scalar tail.
    const __m128 zero = _mm_setzero_ps(), inf = _mm_set1_ps(kInf), ninf = _mm_set1_ps(-kInf);
    auto lo_hi = [&](__m128 d, __m128* lo, __m128* hi) {
      const __m128 ok = _mm_and_ps(_mm_cmpgt_ps(d, zero), _mm_cmplt_ps(d, inf));
      *lo = _mm_or_ps(_mm_and_ps(ok, d), _mm_andnot_ps(ok, inf));
      *hi = _mm_or_ps(_mm_and_ps(ok, d), _mm_andnot_ps(ok, ninf));
    };
    for (; 2 * x + 8 <= width_ && x + 4 <= dst.width; x += 4) {
      __m128 a0l, a0h, a1l, a1h, b0l, b0h, b1l, b1h;
      lo_hi(_mm_loadu_ps(r0 + 2 * x), &a0l, &a0h);
      lo_hi(_mm_loadu_ps(r0 + 2 * x + 4), &a1l, &a1h);
      lo_hi(_mm_loadu_ps(r1 + 2 * x), &b0l, &b0h);
      lo_hi(_mm_loadu_ps(r1 + 2 * x + 4), &b1l, &b1h);
      const __m128 m0 = _mm_min_ps(a0l, b0l), m1 = _mm_min_ps(a1l, b1l);  // pixel columns 0-7
      const __m128 n0 = _mm_max_ps(a0h, b0h), n1 = _mm_max_ps(a1h, b1h);
      const __m128 tmin = _mm_min_ps(_mm_shuffle_ps(m0, m1, _MM_SHUFFLE(2, 0, 2, 0)),
                                     _mm_shuffle_ps(m0, m1, _MM_SHUFFLE(3, 1, 3, 1)));
      const __m128 tmax = _mm_max_ps(_mm_shuffle_ps(n0, n1, _MM_SHUFFLE(2, 0, 2, 0)),
                                     _mm_shuffle_ps(n0, n1, _MM_SHUFFLE(3, 1, 3, 1)));
      float* f = reinterpret_cast<float*>(o + x);
      _mm_storeu_ps(f, _mm_unpacklo_ps(tmin, tmax));
      _mm_storeu_ps(f + 4, _mm_unpackhi_ps(tmin, tmax));
    }
#endif
    const std::size_t y0 = static_cast<std::size_t>(2 * y) * width_;
    const std::size_t y1 = static_cast<std::size_t>(std::min(2 * y + 1, height_ - 1)) * width_;
    for (; x < dst.width; ++x) {
      const std::size_t x0 = static_cast<std::size_t>(2 * x);
      const std::size_t x1 = static_cast<std::size_t>(std::min(2 * x + 1, width_ - 1));
      o[x] =
          Merge(Merge(texel0(y0 + x0), texel0(y0 + x1)), Merge(texel0(y1 + x0), texel0(y1 + x1)));
    }
  }
}

void MinMaxPyramid::BuildCover(int cover_levels) {
  cover_levels_ = std::max(0, cover_levels);
  if (cover_levels_ == 0) return;
  const Level& l1 = levels_[1];
  const int w = l1.width, h = l1.height;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  cover_stride_ = n;
  cover_min_.resize(n * static_cast<std::size_t>(cover_levels_));
  cover_max_.resize(cover_min_.size());
  const MinMax* t = mip_.data() + l1.offset;
  for (std::size_t i = 0; i < n; ++i) {
    cover_min_[i] = t[i].min_m;
    cover_max_[i] = t[i].max_m;
  }
  // Level k from k - 1: four blocks of 2^(k-1) texels, offsets clamped at the image's edge.
  for (int k = 1; k < cover_levels_; ++k) {
    const int s = 1 << (k - 1);
    const float* pmin = cover_min_.data() + n * static_cast<std::size_t>(k - 1);
    const float* pmax = cover_max_.data() + n * static_cast<std::size_t>(k - 1);
    float* qmin = cover_min_.data() + n * static_cast<std::size_t>(k);
    float* qmax = cover_max_.data() + n * static_cast<std::size_t>(k);
    for (int y = 0; y < h; ++y) {
      const std::size_t r0 = static_cast<std::size_t>(y) * w;
      const std::size_t r1 = static_cast<std::size_t>(std::min(y + s, h - 1)) * w;
      const int inner = std::max(0, w - s);  // x + s stays inside the row
      int x = 0;
#if defined(__SSE2__)
      // _mm_min_ps(a, b) is a < b ? a : b, as the scalar tail: the same values.
      for (; x + 4 <= inner; x += 4) {
        const __m128 a = _mm_min_ps(_mm_loadu_ps(pmin + r0 + x), _mm_loadu_ps(pmin + r0 + x + s));
        const __m128 b = _mm_min_ps(_mm_loadu_ps(pmin + r1 + x), _mm_loadu_ps(pmin + r1 + x + s));
        _mm_storeu_ps(qmin + r0 + x, _mm_min_ps(a, b));
        const __m128 c = _mm_max_ps(_mm_loadu_ps(pmax + r0 + x), _mm_loadu_ps(pmax + r0 + x + s));
        const __m128 d = _mm_max_ps(_mm_loadu_ps(pmax + r1 + x), _mm_loadu_ps(pmax + r1 + x + s));
        _mm_storeu_ps(qmax + r0 + x, _mm_max_ps(c, d));
      }
#endif
      for (; x < w; ++x) {
        const std::size_t x1 = static_cast<std::size_t>(std::min(x + s, w - 1));
        qmin[r0 + x] = Min(Min(pmin[r0 + x], pmin[r0 + x1]), Min(pmin[r1 + x], pmin[r1 + x1]));
        qmax[r0 + x] = Max(Max(pmax[r0 + x], pmax[r0 + x1]), Max(pmax[r1 + x], pmax[r1 + x1]));
      }
    }
  }
}

bool MinMaxPyramid::AnyInRange(const float* depth_m, int u_lo, int u_hi, int v_lo, int v_hi,
                               float lo_m, float hi_m) const {
  if (const std::optional<MinMax> c = Cover(u_lo, u_hi, v_lo, v_hi);
      c && (c->min_m > hi_m || c->max_m < lo_m)) {
    return false;  // every pixel of a superset of the box is nearer, or farther, or no return
  }
  // What the cover leaves is mostly a box cut by a depth edge, on both halves of it alike
  // (halving it and asking the halves' covers was slower).
  return ScanInRange(depth_m, u_lo, u_hi, v_lo, v_hi, lo_m, hi_m);
}

bool MinMaxPyramid::ScanInRange(const float* depth_m, int u_lo, int u_hi, int v_lo, int v_hi,
                                float lo_m, float hi_m) const {
#if defined(__SSE2__)
  // Boxes up to 48 pixels wide (all but cells a hand's breadth from the camera): every pixel,
  // four at a time, one branch a row; cheaper than visiting 4x4 blocks.
  if (u_hi - u_lo < 48) {
    const __m128 vlo = _mm_set1_ps(lo_m), vhi = _mm_set1_ps(hi_m);
    for (int y = v_lo; y <= v_hi; ++y) {
      const float* row = depth_m + static_cast<std::size_t>(y) * width_;
      __m128 any = _mm_setzero_ps();
      int x = u_lo;
      for (; x + 3 <= u_hi; x += 4) {
        const __m128 d = _mm_loadu_ps(row + x);
        any = _mm_or_ps(any, _mm_and_ps(_mm_cmpge_ps(d, vlo), _mm_cmple_ps(d, vhi)));
      }
      bool tail = false;
      for (; x <= u_hi; ++x) tail |= (row[x] >= lo_m) & (row[x] <= hi_m);
      if (tail || _mm_movemask_ps(any) != 0) return true;
    }
    return false;
  }
#endif
  // Level-2 blocks (4x4 pixels) whose range misses [lo, hi] are skipped; the others are read
  // pixel by pixel (level 0 of the mip may not be built).
  const int L = std::min(2, static_cast<int>(levels_.size()) - 1);
  const Level& lv = levels_[L];
  const MinMax* t = mip_.data() + lv.offset;
  for (int ty = v_lo >> L; ty <= (v_hi >> L); ++ty) {
    const int y0 = std::max(v_lo, ty << L), y1 = std::min(v_hi, ((ty + 1) << L) - 1);
    for (int tx = u_lo >> L; tx <= (u_hi >> L); ++tx) {
      const MinMax m = t[static_cast<std::size_t>(ty) * lv.width + tx];
      if (m.min_m > hi_m || m.max_m < lo_m) continue;  // no pixel of the block in range
      const int x0 = std::max(u_lo, tx << L), x1 = std::min(u_hi, ((tx + 1) << L) - 1);
      const bool whole = x0 == (tx << L) && y0 == (ty << L) &&
                         x1 == std::min(width_, (tx + 1) << L) - 1 &&
                         y1 == std::min(height_, (ty + 1) << L) - 1;
      if (whole && ((m.min_m >= lo_m && m.min_m <= hi_m) || (m.max_m >= lo_m && m.max_m <= hi_m))) {
        return true;
      }
      // At most 4 pixels a row: test them all, branch once a row (the outcome of one pixel is
      // as good as random, a branch per pixel mispredicts).
      for (int y = y0; y <= y1; ++y) {
        const float* row = depth_m + static_cast<std::size_t>(y) * width_;
        bool any = false;
        for (int x = x0; x <= x1; ++x) any |= (row[x] >= lo_m) & (row[x] <= hi_m);
        if (any) return true;
      }
    }
  }
  return false;
}

MinMaxPyramid::WindowRef MinMaxPyramid::WindowFor(int u_lo, int u_hi, int v_lo, int v_hi) const {
  const int span = std::max(std::max(u_hi - u_lo, v_hi - v_lo), 1);
  int level = static_cast<int>(std::bit_width(static_cast<unsigned>(span - 1)));  // 2^L >= span
  level = std::min(level, static_cast<int>(levels_.size()) - 1);
  return {level, u_lo >> level, v_lo >> level};
}

}  // namespace ilot::perception
