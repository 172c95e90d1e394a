// Exact Euclidean distance transforms on N-D grids (1 <= N <= 6), with per-axis weights,
// periodic (wrapping) axes and the projection (nearest obstacle) map.
// THESIS-DIGEST.md §4: Felzenszwalb-Huttenlocher separable lower envelope of parabolas, and the
// thesis's segment optimisation (runs of equal g become one flat segment); both are kept, plus a
// SIMD direct min-plus for short axes (kDirect), and kAuto chooses per axis from `ilot-bench edt`.
// 2-D grids whose axis 0 does not wrap (images, planar C-spaces) take their own path: a
// vectorised two-sweep scan down the columns, then the row pass in place along the contiguous
// rows, where kAuto chooses per row (direct when a cheap bound on its work is small, else
// segments when the row has long runs of equal values, else FH).
//
//   ilot::edt::GridShape shape{.dims = {20, 19, 36, 16}, .periodic = {false, false, true, false}};
//   std::vector<float> d2(shape.Cells());
//   auto st = ilot::edt::SquaredDistance(shape, obstacles, d2, {});
//
// Layout: row-major, the LAST axis varies fastest (NumPy C order).
// Threading: functions are reentrant; `Options::threads` > 1 splits each pass over lines, run
// by the caller plus helpers from a process-wide pool (started on first use, never stopped). A
// helper that starts late finds the work taken, so a busy machine degrades to fewer threads
// instead of waiting on a barrier.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"

namespace ilot::edt {

inline constexpr int kMaxDims = 6;

struct GridShape {
  std::vector<int> dims{};       ///< cells per axis, row-major, last axis fastest
  std::vector<bool> periodic{};  ///< per axis; empty = no axis wraps
  std::vector<float> weights{};  ///< per-axis length of one cell step; empty = all 1
  [[nodiscard]] int64_t Cells() const;
  [[nodiscard]] int Rank() const { return static_cast<int>(dims.size()); }
};

enum class Algorithm {
  kFelzenszwalb,  ///< plain FH 2012 lower envelope of parabolas per line
  kSegments,      ///< thesis Algorithm 6: runs of equal g merged into flat segments
  kAuto,          ///< whichever the benchmark found faster, chosen per axis (see ResolveAlgorithm)
  kDirect,        ///< per line min over all cells, 16 lines at a time in SIMD, candidates in
                  ///< order of distance with early exit; O(n^2) worst case, for short axes
};

struct Options {
  Algorithm algorithm = Algorithm::kAuto;
  int threads = 1;  ///< <= 0: std::thread::hardware_concurrency()
  /// threads > 1: run on the calling thread alone while the 1-minute load average exceeds the
  /// cores + 1 (helpers then rarely run alongside, and waiting for them costs time slices).
  bool adapt_to_load = false;
};

/// Squared Euclidean distance (in weighted cell units) from every cell to the nearest cell with
/// obstacle[i] != 0; 0 on obstacles, +inf everywhere when there is no obstacle.
/// `nearest`, if not empty, receives the flat index of one nearest obstacle cell (-1 if none).
/// @returns InvalidArgument on a bad shape (rank 0 or > kMaxDims, dims < 1, size mismatch).
absl::Status SquaredDistance(const GridShape& shape, std::span<const uint8_t> obstacle,
                             std::span<float> dist2, std::span<int32_t> nearest,
                             const Options& options = {});

/// Same, returning distances (sqrt of the above).
absl::Status Distance(const GridShape& shape, std::span<const uint8_t> obstacle,
                      std::span<float> dist, std::span<int32_t> nearest,
                      const Options& options = {});

/// D_adapt = min(D, D_human / k_h), k_h >= 1 (THESIS-DIGEST.md §4). All spans of equal size.
/// @returns InvalidArgument on a size mismatch or k_h < 1 (or not finite).
absl::Status FuseHuman(std::span<const float> dist, std::span<const float> dist_human, float k_h,
                       std::span<float> out);

/// Outputs of AdaptiveDistance; every span has shape.Cells() elements except the optional
/// nearest maps, which may be empty.
struct AdaptiveMaps {
  std::span<float> dist{};             ///< D: distance to the nearest obstacle
  std::span<float> dist_human{};       ///< D_human: distance to the nearest human cell
  std::span<float> adapt{};            ///< D_adapt = min(D, D_human / k_h)
  std::span<int32_t> nearest{};        ///< optional projection map for D
  std::span<int32_t> nearest_human{};  ///< optional projection map for D_human
};

/// Both distance maps and their fusion in one call, sharing the passes over memory and the
/// threads: equivalent to Distance(obstacle), Distance(human), FuseHuman(k_h), but faster.
absl::Status AdaptiveDistance(const GridShape& shape, std::span<const uint8_t> obstacle,
                              std::span<const uint8_t> human, float k_h, const AdaptiveMaps& out,
                              const Options& options = {});

/// The algorithm kAuto uses for the strided passes of an axis of `n` cells (never kAuto).
/// The last (contiguous) axis always uses a two-sweep 1-D scan (on the 2-D path: axis 0).
[[nodiscard]] Algorithm ResolveAlgorithm(int n);
/// The algorithm kAuto uses for most cells of `shape` (that of its longest strided axis; on the
/// 2-D path kDirect, the row pass's first choice).
[[nodiscard]] Algorithm ResolveAlgorithm(const GridShape& shape);

/// Checks `shape` (rank, dims, weights, periodic flags, cell count fits int32).
absl::Status ValidateShape(const GridShape& shape);

}  // namespace ilot::edt
