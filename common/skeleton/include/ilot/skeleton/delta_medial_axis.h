// The delta-medial axis (Marie, Labbani-Igbida & Mouaddib 2013; THESIS-DIGEST.md §5) of the free
// part of an N-D grid, evaluated on demand per cell with a memo, plus the full-grid version used
// as the reference in tests.
//
//   auto topo = ilot::skeleton::GridTopology::Create({64, 64});
//   auto dma = ilot::skeleton::DeltaMedialAxis::Create(*topo, distance, nearest, {.delta = 2.0});
//   if (dma->IsSkeleton(cell)) { ... }
//
// Discrete criterion (documented choice). Inputs: D (distance to the nearest obstacle cell, 0 on
// obstacles, in weighted cells) and P (flat index of one nearest obstacle cell, -1 if none), e.g.
// from ilot::edt::Distance with the same periodic axes and weights. A free cell x (D(x) > 0) is
// on the skeleton iff
//   (1) D(x) > delta, and
//   (2) some neighbour x' of x (the 2N axis neighbours: exactly {x' : |x - x'| <= 1} on the
//       lattice, the thesis's Upsilon(x); periodic axes wrap) is free, satisfies
//       D(x) >= D(x')  (ties keep BOTH cells: on even-width corridors the axis is two cells
//       thick instead of having gaps, as the strict thesis form D(x) > D(x') would give), and
//   (3) the segment [P(x), P(x')] (minimal image on periodic axes) holds a point c with
//       D(c) > delta.
// For (3): any such c is an obstacle-free disc centre at distance >= D(c) from both obstacle
// end points, so |P(x) - P(x')| > 2 delta is NECESSARY; it is the "common discrete form"
// (SegmentTest::kLength). It is not sufficient (the chord may run close to other obstacles), so
// the default SegmentTest::kSampled first applies that cheap test and then samples the segment
// every <= 0.5 cell, reading D at the nearest cell of each sample. Clause (1) is implied by (2)-(3)
// in the continuous setting (c lies in the obstacle-free ball of radius D(x) around x, so
// D(c) <= |P(x) - P(x')| / 2 <= D(x)) but only up to half a cell on a grid; it is stated
// explicitly so that every skeleton cell has clearance > delta.
//
// Threading: one instance per thread (IsSkeleton mutates the memo); const methods are reentrant.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/skeleton/grid_topology.h"

namespace ilot::skeleton {

enum class SegmentTest {
  kSampled,  ///< |P(x)-P(x')| > 2 delta, then D > delta at a sample of the segment (default)
  kLength,   ///< only |P(x)-P(x')| > 2 delta (cheaper, a superset of kSampled)
};

struct SkeletonOptions {
  double delta = 2.0;  ///< clearance threshold, weighted cells, >= 0
  SegmentTest segment_test = SegmentTest::kSampled;
};

/// What Update() did to the memo (the incremental-replanning measurement).
struct UpdateStats {
  int64_t changed_cells = 0;  ///< cells whose D or P differ from the previous maps
  int64_t flipped_cells = 0;  ///< cells whose "D > delta" bit flipped (kSampled dependency)
  int64_t invalidated = 0;    ///< memo entries dropped
  int64_t retained = 0;       ///< memo entries kept
};

class DeltaMedialAxis {
 public:
  /// Copies the maps. @returns InvalidArgument on size mismatch, delta < 0 or an out-of-range P.
  static absl::StatusOr<DeltaMedialAxis> Create(GridTopology topology,
                                                std::span<const float> distance,
                                                std::span<const int32_t> nearest,
                                                SkeletonOptions options = {});

  /// Memoised membership test. A cell outside [0, Cells()) is a caller bug: checked, it aborts
  /// with a message (ilot/util/check.h).
  bool IsSkeleton(int64_t cell);
  /// Same criterion without the memo.
  [[nodiscard]] bool Evaluate(int64_t cell) const;
  /// Full-grid skeleton (1 = on it), the brute-force reference; does not touch the memo.
  [[nodiscard]] std::vector<uint8_t> ComputeAll() const;

  /// Replaces the maps by new ones (same topology) and drops only the memo entries that may
  /// have changed: cells whose D or P changed and their axis neighbours; for kSampled also memo
  /// entries within D(x) + 1 + half a cell diagonal of a cell whose "D > delta" bit flipped.
  absl::StatusOr<UpdateStats> Update(std::span<const float> distance,
                                     std::span<const int32_t> nearest);

  /// Drops the whole memo.
  void ClearMemo();
  /// Number of Evaluate() calls made by IsSkeleton() since creation or ResetCounters().
  [[nodiscard]] int64_t evaluations() const { return evaluations_; }
  /// Number of cells currently memoised.
  [[nodiscard]] int64_t MemoSize() const;
  void ResetCounters() { evaluations_ = 0; }

  [[nodiscard]] const GridTopology& topology() const { return topology_; }
  [[nodiscard]] const SkeletonOptions& options() const { return options_; }
  [[nodiscard]] std::span<const float> distance() const { return distance_; }
  [[nodiscard]] std::span<const int32_t> nearest() const { return nearest_; }

 private:
  DeltaMedialAxis(GridTopology topology, SkeletonOptions options)
      : topology_(std::move(topology)), options_(options) {}
  [[nodiscard]] bool SegmentClears(const Coord& a, const Coord& d) const;
  [[nodiscard]] bool Known(int64_t c) const { return (known_[c >> 6] >> (c & 63)) & 1U; }
  void Forget(int64_t c) { known_[c >> 6] &= ~(uint64_t{1} << (c & 63)); }

  GridTopology topology_;
  SkeletonOptions options_;
  std::vector<float> distance_;
  std::vector<int32_t> nearest_;
  std::vector<uint64_t> known_;  ///< memo bitset: value computed
  std::vector<uint64_t> value_;  ///< memo bitset: value (valid where known_)
  int64_t evaluations_ = 0;
};

}  // namespace ilot::skeleton
