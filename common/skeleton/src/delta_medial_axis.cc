#include "ilot/skeleton/delta_medial_axis.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "absl/strings/str_cat.h"
#include "ilot/util/check.h"

namespace ilot::skeleton {
namespace {

absl::Status CheckMaps(const GridTopology& t, std::span<const float> distance,
                       std::span<const int32_t> nearest) {
  if (static_cast<int64_t>(distance.size()) != t.Cells() ||
      static_cast<int64_t>(nearest.size()) != t.Cells()) {
    return absl::InvalidArgumentError(absl::StrCat("maps must have ", t.Cells(), " cells, got ",
                                                   distance.size(), " and ", nearest.size()));
  }
  for (const int32_t p : nearest) {
    if (p < -1 || p >= t.Cells()) return absl::InvalidArgumentError("projection out of range");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<DeltaMedialAxis> DeltaMedialAxis::Create(GridTopology topology,
                                                        std::span<const float> distance,
                                                        std::span<const int32_t> nearest,
                                                        SkeletonOptions options) {
  if (!(options.delta >= 0.0) || !std::isfinite(options.delta)) {
    return absl::InvalidArgumentError("delta must be finite and >= 0");
  }
  if (auto st = CheckMaps(topology, distance, nearest); !st.ok()) return st;
  DeltaMedialAxis dma(std::move(topology), options);
  dma.distance_.assign(distance.begin(), distance.end());
  dma.nearest_.assign(nearest.begin(), nearest.end());
  const size_t words = static_cast<size_t>((dma.topology_.Cells() + 63) / 64);
  dma.known_.assign(words, 0);
  dma.value_.assign(words, 0);
  return dma;
}

bool DeltaMedialAxis::SegmentClears(const Coord& a, const Coord& d) const {
  const int rank = topology_.Rank();
  int span = 0;
  for (int i = 0; i < rank; ++i) span = std::max(span, std::abs(d[i]));
  const int n = 2 * span;  // samples every <= 0.5 cell along every axis
  const float delta = static_cast<float>(options_.delta);
  auto clear_at = [&](int k) {
    Coord c{};
    for (int i = 0; i < rank; ++i) {
      c[i] = a[i] + static_cast<int>(std::lround(static_cast<double>(d[i]) * k / n));
    }
    if (!topology_.Normalize(c)) return false;
    return distance_[topology_.Index(c)] > delta;
  };
  if (clear_at(n / 2)) return true;  // the midpoint is the likeliest maximum
  for (int k = 1; k < n; ++k) {
    if (k != n / 2 && clear_at(k)) return true;
  }
  return false;
}

bool DeltaMedialAxis::Evaluate(int64_t cell) const {
  const float dx = distance_[cell];
  if (!(static_cast<double>(dx) > options_.delta)) return false;
  const int32_t px = nearest_[cell];
  if (px < 0) return false;  // no obstacle anywhere: no medial axis
  const int rank = topology_.Rank();
  // Projections are lifted next to the cells that see them (x + minimal-image displacement to
  // P(x)), so on periodic axes the segment runs through the free space between x and x' rather
  // than the short way round the torus.
  const Coord cx = topology_.Coords(cell);
  const Coord vx = topology_.Displacement(cx, topology_.Coords(px));
  Coord a{};
  for (int i = 0; i < rank; ++i) a[i] = cx[i] + vx[i];
  const double min_len2 = 4.0 * options_.delta * options_.delta;
  for (int axis = 0; axis < rank; ++axis) {
    for (int dir = -1; dir <= 1; dir += 2) {
      const int64_t nb = topology_.Step(cell, axis, dir);
      if (nb < 0) continue;
      const float dn = distance_[nb];
      if (!(dn > 0.0F) || dn > dx) continue;
      const int32_t pn = nearest_[nb];
      if (pn < 0) continue;
      const Coord cn = topology_.Coords(nb);
      const Coord vn = topology_.Displacement(cn, topology_.Coords(pn));
      Coord d{};
      for (int i = 0; i < rank; ++i) d[i] = cx[i] + (i == axis ? dir : 0) + vn[i] - a[i];
      if (topology_.SquaredLength(d) <= min_len2) continue;
      if (options_.segment_test == SegmentTest::kLength || SegmentClears(a, d)) return true;
    }
  }
  return false;
}

bool DeltaMedialAxis::IsSkeleton(int64_t cell) {
  ILOT_CHECK(cell >= 0 && cell < topology_.Cells(),
             "DeltaMedialAxis::IsSkeleton: cell outside the grid");
  const size_t w = static_cast<size_t>(cell >> 6);
  const uint64_t bit = uint64_t{1} << (cell & 63);
  if (known_[w] & bit) return (value_[w] & bit) != 0;
  ++evaluations_;
  const bool v = Evaluate(cell);
  known_[w] |= bit;
  if (v) {
    value_[w] |= bit;
  } else {
    value_[w] &= ~bit;
  }
  return v;
}

std::vector<uint8_t> DeltaMedialAxis::ComputeAll() const {
  std::vector<uint8_t> out(static_cast<size_t>(topology_.Cells()));
  for (int64_t c = 0; c < topology_.Cells(); ++c) out[c] = Evaluate(c) ? 1 : 0;
  return out;
}

void DeltaMedialAxis::ClearMemo() { std::fill(known_.begin(), known_.end(), 0); }

int64_t DeltaMedialAxis::MemoSize() const {
  int64_t n = 0;
  for (const uint64_t w : known_) n += std::popcount(w);
  return n;
}

absl::StatusOr<UpdateStats> DeltaMedialAxis::Update(std::span<const float> distance,
                                                    std::span<const int32_t> nearest) {
  if (auto st = CheckMaps(topology_, distance, nearest); !st.ok()) return st;
  UpdateStats stats;
  const int64_t before = MemoSize();
  const int rank = topology_.Rank();
  const float delta = static_cast<float>(options_.delta);
  std::vector<int64_t> flipped;
  // Memo entries dropped by the kSampled rule keep the old D for their radius, so collect the
  // radius before the maps are overwritten.
  // Runs of kRun cells whose D and P are bitwise unchanged are skipped with memcmp (D has no
  // NaN, so bitwise equal means equal); the others are compared cell by cell.
  constexpr int64_t kRun = 64;
  const int64_t cells = topology_.Cells();
  for (int64_t base = 0; base < cells; base += kRun) {
    const int64_t end = std::min(cells, base + kRun);
    const size_t n = static_cast<size_t>(end - base);
    if (std::memcmp(&distance_[base], &distance[base], n * sizeof(float)) == 0 &&
        std::memcmp(&nearest_[base], &nearest[base], n * sizeof(int32_t)) == 0) {
      continue;
    }
    for (int64_t c = base; c < end; ++c) {
      const float d_old = distance_[c];
      const float d_new = distance[c];
      const bool changed = d_old != d_new || nearest_[c] != nearest[c];
      if (!changed) continue;
      ++stats.changed_cells;
      if ((d_old > delta) != (d_new > delta)) flipped.push_back(c);
      Forget(c);
      for (int axis = 0; axis < rank; ++axis) {
        for (int dir = -1; dir <= 1; dir += 2) {
          const int64_t nb = topology_.Step(c, axis, dir);
          if (nb >= 0) Forget(nb);
        }
      }
    }
  }
  stats.flipped_cells = static_cast<int64_t>(flipped.size());
  if (options_.segment_test == SegmentTest::kSampled && !flipped.empty()) {
    double diag2 = 0.0;
    for (int i = 0; i < rank; ++i) diag2 += topology_.Weight(i) * topology_.Weight(i);
    const double slack = 1.0 + 0.5 * std::sqrt(diag2);
    // The flipped cells in blocks of kBlock^N lattice cells, each with the bounding box of its
    // cells (non-periodic axes): a memo entry only tests the cells of blocks whose box is within
    // its radius, instead of every flipped cell (same set of entries dropped).
    constexpr int kBlock = 4;
    struct Block {
      Coord lo, hi;
      std::vector<Coord> cells;
    };
    std::vector<Block> blocks;
    {
      std::vector<std::pair<int64_t, int64_t>> keyed;  // (block key, flipped cell)
      keyed.reserve(flipped.size());
      for (const int64_t f : flipped) {
        const Coord c = topology_.Coords(f);
        int64_t key = 0;
        for (int i = 0; i < rank; ++i) key = key * (topology_.Dim(i) / kBlock + 1) + c[i] / kBlock;
        keyed.emplace_back(key, f);
      }
      std::sort(keyed.begin(), keyed.end());
      for (size_t k = 0; k < keyed.size(); ++k) {
        if (k == 0 || keyed[k].first != keyed[k - 1].first) {
          Block b;
          b.lo.fill(std::numeric_limits<int>::max());
          b.hi.fill(std::numeric_limits<int>::min());
          blocks.push_back(std::move(b));
        }
        Block& b = blocks.back();
        const Coord c = topology_.Coords(keyed[k].second);
        for (int i = 0; i < rank; ++i) {
          b.lo[i] = std::min(b.lo[i], c[i]);
          b.hi[i] = std::max(b.hi[i], c[i]);
        }
        b.cells.push_back(c);
      }
    }
    Coord lo{}, hi{};  // bounding box of all flipped cells (not used on periodic axes)
    lo.fill(std::numeric_limits<int>::max());
    hi.fill(std::numeric_limits<int>::min());
    for (const Block& b : blocks) {
      for (int i = 0; i < rank; ++i) {
        lo[i] = std::min(lo[i], b.lo[i]);
        hi[i] = std::max(hi[i], b.hi[i]);
      }
    }
    auto gap2 = [&](const Coord& x, const Coord& box_lo, const Coord& box_hi) {
      double g2 = 0.0;
      for (int i = 0; i < rank; ++i) {
        if (topology_.Periodic(i)) continue;
        const double g = std::max({0, box_lo[i] - x[i], x[i] - box_hi[i]}) * topology_.Weight(i);
        g2 += g * g;
      }
      return g2;
    };
    for (size_t w = 0; w < known_.size(); ++w) {
      uint64_t bits = known_[w];
      while (bits != 0) {
        const int b = std::countr_zero(bits);
        bits &= bits - 1;
        const int64_t x = static_cast<int64_t>(w) * 64 + b;
        // A cell with D <= delta is "no" by clause (1) whatever its segments see.
        if (!(distance_[x] > delta) && !(distance[x] > delta)) continue;
        const double r = static_cast<double>(std::max(distance_[x], distance[x])) + slack;
        const Coord cx = topology_.Coords(x);
        if (gap2(cx, lo, hi) > r * r) continue;
        bool stale = false;
        for (const Block& blk : blocks) {
          if (gap2(cx, blk.lo, blk.hi) > r * r) continue;
          for (const Coord& f : blk.cells) {
            if (topology_.SquaredLength(topology_.Displacement(cx, f)) <= r * r) {
              stale = true;
              break;
            }
          }
          if (stale) break;
        }
        if (stale) Forget(x);
      }
    }
  }
  std::copy(distance.begin(), distance.end(), distance_.begin());
  std::copy(nearest.begin(), nearest.end(), nearest_.begin());
  stats.retained = MemoSize();
  stats.invalidated = before - stats.retained;
  return stats;
}

}  // namespace ilot::skeleton
