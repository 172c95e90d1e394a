// Separable exact EDT. Axis order: the last (contiguous) axis first with a two-sweep 1-D scan,
// then axes N-2 .. 1 inside each slab of axis 0 (a slab is independent of the others for those
// passes and stays in cache), then phase 2 (axis 0) once every slab is done. Strided passes
// gather kBlock neighbouring lines into a line buffer (transposed), run the 1-D lower envelope
// in place and scatter back; or (kDirect) run a SIMD min-plus over 16 neighbouring lines at
// once, branch-free, which beats the envelope on the short axes of C-space grids.
// 2-D with axis 0 not periodic (RunPlan2d): the two-sweep scan runs DOWN the columns instead,
// vectorised across neighbouring columns (row-contiguous, no gather), and the exact pass runs
// along the contiguous rows in place, no transposition; kAuto picks that row's kernel from
// ProfileRow. (The strided FH of the general path was 2-3x slower there, and the column-direct
// kernel with its n^2 candidate tables far slower on 1024-row images.)
// Periodic axes: the envelope runs on the line unrolled to [-h, n + h), h = (n - 1) / 2: the
// wrapped distance min(|q - p|, n - |q - p|) <= h is attained by an image p - n, p or p + n
// inside that window for every q in [0, n), so the envelope over the window is exact (the test
// PeriodicLinesOfEverySmallLength checks every n <= 9 against brute force, and h one smaller
// fails it). kDirect uses the minimum-image distance table directly.
#include "ilot/edt/edt.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "ilot/util/clock.h"
#include "ilot/util/parallel.h"

namespace ilot::edt {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kBlock = 16;          // lines gathered per strided block (16 floats = 64 bytes)
constexpr int kFar = 1 << 29;       // "no obstacle" sentinel distance in the 1-D scan
constexpr int kDirectLimit = 1024;  // kDirect beyond this length falls back to FH (n^2 tables)
// kAuto: the direct kernel up to kDirectMaxLen cells; on axes longer than kDirectNoBudgetLen a
// block is handed to FH once it has tried more than kDirectBudget candidates per cell, and the
// next blocks go to FH directly (tuned with `ilot-bench edt`, see ResolveAlgorithm).
constexpr int kDirectMaxLen = 1024;
constexpr int kDirectNoBudgetLen = 128;
constexpr int64_t kDirectBudget = 32;
// 2-D grids: columns per unit of the column scan (a 1024-row unit stays in L2), the cost model
// of kAuto's choice per row (in radius steps of the row-direct kernel, from `ilot-bench edt`:
// random images go direct, rows across filled shapes to segments, long free rows to FH) and the
// cells per unit of the row pass.
constexpr int kColumnChunk = 128;
constexpr int64_t kFhStepsPerCell = 3;
constexpr int64_t kSegStepsPerCell = 1;
constexpr int64_t kSegStepsPerRun = 4;
constexpr int64_t kRowUnitCells = 8192;

struct Axis {
  int n = 1;           // cells along the axis
  int64_t stride = 1;  // flat-index step of one cell along the axis
  float w2 = 1.0F;     // squared weight
  bool periodic = false;
  int half = 0;                              // periodic: cells unrolled on each side ((n - 1) / 2)
  int ext = 1;                               // length of the unrolled line
  Algorithm alg = Algorithm::kFelzenszwalb;  // for strided passes: kFelzenszwalb/kSegments/kDirect
  // kDirect: for each q, the cells p in increasing distance order and that squared distance.
  // direct_budget: candidates per cell (on average over a block) before handing the block to
  // FH; < 0 = never (explicit kDirect).
  int64_t direct_budget = -1;
  bool choose_per_row = false;  // 2-D row pass under kAuto: RowPass picks each row's kernel
  std::vector<int> order_p;
  std::vector<float> order_d2;
};

struct Plan {
  int rank = 0;
  bool two_d = false;  // rank 2, axis 0 not periodic: RunPlan2d
  int64_t cells = 0;
  std::vector<Axis> axes;
  int max_ext = 1;
};

Plan MakePlan(const GridShape& shape, Algorithm algorithm) {
  Plan p;
  p.rank = shape.Rank();
  p.two_d = p.rank == 2 && (shape.periodic.empty() || !shape.periodic[0]);
  p.axes.resize(static_cast<size_t>(p.rank));
  int64_t stride = 1;
  for (int a = p.rank - 1; a >= 0; --a) {
    Axis& ax = p.axes[static_cast<size_t>(a)];
    ax.n = shape.dims[static_cast<size_t>(a)];
    ax.stride = stride;
    stride *= ax.n;
    const float w = shape.weights.empty() ? 1.0F : shape.weights[static_cast<size_t>(a)];
    ax.w2 = w * w;
    ax.periodic = !shape.periodic.empty() && shape.periodic[static_cast<size_t>(a)];
    ax.half = ax.periodic ? (ax.n - 1) / 2 : 0;
    ax.ext = ax.n + 2 * ax.half;
    p.max_ext = std::max(p.max_ext, ax.ext);
    if (p.two_d) {
      // Axis 0 is the column scan; axis 1 the row pass (RowPass), where kAuto chooses the kernel
      // per row (the row-direct kernel needs no tables, so any length may use it).
      ax.alg = algorithm == Algorithm::kAuto ? Algorithm::kDirect : algorithm;
      ax.choose_per_row = algorithm == Algorithm::kAuto;
      if (algorithm == Algorithm::kDirect && ax.n > kDirectLimit) {
        ax.alg = Algorithm::kFelzenszwalb;
      }
      continue;
    }
    ax.alg = algorithm == Algorithm::kAuto ? ResolveAlgorithm(ax.n) : algorithm;
    if (algorithm == Algorithm::kAuto && ax.alg == Algorithm::kDirect &&
        ax.n > kDirectNoBudgetLen) {
      ax.direct_budget = kDirectBudget;
    }
    if (ax.alg == Algorithm::kDirect && ax.n > kDirectLimit) ax.alg = Algorithm::kFelzenszwalb;
    if (ax.alg == Algorithm::kDirect && a != p.rank - 1) {
      // Candidates by increasing distance: q, q -+ 1, q -+ 2, ... (wrapping if periodic).
      const int n = ax.n;
      ax.order_p.reserve(static_cast<size_t>(n) * n);
      ax.order_d2.reserve(static_cast<size_t>(n) * n);
      for (int q = 0; q < n; ++q) {
        const size_t begin = ax.order_p.size();
        for (int r = 0; ax.order_p.size() - begin < static_cast<size_t>(n); ++r) {
          const float d2 = ax.w2 * static_cast<float>(r * r);
          for (int side = 0; side < 2; ++side) {
            // The second side is the same cell for r = 0, and when both sides meet half-way
            // round a periodic axis of even length.
            if (side == 1 && (r == 0 || (ax.periodic && 2 * r == n))) continue;
            int cell = side == 0 ? q - r : q + r;
            if (ax.periodic) cell = ((cell % n) + n) % n;
            if (cell < 0 || cell >= n) continue;
            ax.order_p.push_back(cell);
            ax.order_d2.push_back(d2);
          }
        }
      }
    }
  }
  p.cells = stride;
  return p;
}

// Per-thread scratch: the gathered lines and the envelope of one line.
struct Workspace {
  explicit Workspace(int max_ext)
      : f(static_cast<size_t>(kBlock * max_ext)),
        nn(static_cast<size_t>(kBlock * max_ext)),
        va(static_cast<size_t>(max_ext + 1)),
        vb(static_cast<size_t>(max_ext + 1)),
        key(static_cast<size_t>(max_ext + 1)),
        h(static_cast<size_t>(max_ext + 1)),
        z(static_cast<size_t>(max_ext + 2)),
        na(static_cast<size_t>(max_ext + 1)),
        nb(static_cast<size_t>(max_ext + 1)),
        pos(static_cast<size_t>(max_ext)),
        din(static_cast<size_t>(kBlock * max_ext)),
        dout(static_cast<size_t>(kBlock * max_ext)),
        dnin(static_cast<size_t>(kBlock * max_ext)),
        dnout(static_cast<size_t>(kBlock * max_ext)),
        row(static_cast<size_t>(3 * max_ext + 2 * kBlock)),
        nrow(static_cast<size_t>(3 * max_ext + 2 * kBlock)),
        last(static_cast<size_t>(kColumnChunk)) {}
  std::vector<float> f;
  std::vector<int32_t> nn;
  std::vector<int> va, vb;
  std::vector<float> key, h, z;
  std::vector<int32_t> na, nb;
  std::vector<int> pos;
  // kDirect: a block of kBlock lines interleaved, [cell][lane].
  std::vector<float> din, dout;
  std::vector<int32_t> dnin, dnout;
  // 2-D row pass, kDirect: one line with padding before and after it (RowDirect), and the
  // per-column state of the column scan.
  std::vector<float> row;
  std::vector<int32_t> nrow;
  std::vector<int> last;
};

// ---------------------------------------------------------------------------------------------
// 1-D kernels. A line lives in f[0, m) (m = ext), the cells to produce are f[e0, e0 + n).
// Values are squared distances (+inf = none); nn holds the nearest-obstacle flat indices.

// Felzenszwalb-Huttenlocher: lower envelope of parabolas w2 (q - t)^2 + f[t]. Breakpoints are
// kept scaled by 2 w2 so that building the envelope needs one division per intersection.
template <bool kNearest>
void FhLine(float* f, int32_t* nn, int m, int e0, int n, float w2, Workspace& ws) {
  int* v = ws.va.data();
  float* key = ws.key.data();
  float* fv = ws.h.data();
  float* z = ws.z.data();
  int32_t* vn = ws.na.data();
  int k = -1;
  for (int t = 0; t < m; ++t) {
    const float ft = f[t];
    if (!(ft < kInf)) continue;
    const float kt = ft + w2 * static_cast<float>(t * t);
    float s = -kInf;
    if (k >= 0) {
      // z[0] = -inf, so the loop stops at k = 0 at the latest.
      while (true) {
        s = (kt - key[k]) / static_cast<float>(t - v[k]);
        if (s > z[k]) break;
        --k;
      }
    }
    ++k;
    v[k] = t;
    key[k] = kt;
    fv[k] = ft;
    z[k] = s;
    if constexpr (kNearest) vn[k] = nn[t];
  }
  z[k + 1] = kInf;
  const float two_w2 = 2.0F * w2;
  int j = 0;
  for (int q = e0; q < e0 + n; ++q) {
    const float qs = two_w2 * static_cast<float>(q);
    while (z[j + 1] < qs) ++j;
    const float d = static_cast<float>(q - v[j]);
    f[q] = w2 * d * d + fv[j];
    if constexpr (kNearest) nn[q] = vn[j];
  }
}

// Where the flat-bottomed parabola of the new run [a2, b2] (height h2) drops below that of the
// envelope's last run [a1, b1] (height h1), b1 < a2. g(x) = h + w2 dist(x, [a, b])^2; the
// difference new - old is strictly decreasing, so there is exactly one crossing.
inline float Cross(int a1, int b1, float h1, int a2, int b2, float h2, float w2, float inv_w2,
                   float inv_2w2) {
  const float fa2 = static_cast<float>(a2);
  const float fb1 = static_cast<float>(b1);
  // Left shoulder of the new run against the right shoulder of the old one.
  const float s =
      ((h2 + w2 * fa2 * fa2) - (h1 + w2 * fb1 * fb1)) * inv_2w2 / static_cast<float>(a2 - b1);
  if (s < fb1) {
    // The new run is already lower at b1 (so h2 < h1): its left shoulder meets the old flat
    // part at g = h1, i.e. x = a2 - sqrt((h1 - h2) / w2) (thesis: s = v - sqrt(g_seg^2 -
    // g(v)^2), with g there the unsquared 1-D distance and w = 1).
    if (a1 == b1) return s;
    const float x = fa2 - std::sqrt((h1 - h2) * inv_w2);
    if (x >= static_cast<float>(a1)) return x;
    const float fa1 = static_cast<float>(a1);
    return ((h2 + w2 * fa2 * fa2) - (h1 + w2 * fa1 * fa1)) * inv_2w2 / static_cast<float>(a2 - a1);
  }
  if (s > fa2) {
    // Still higher at a2 (h2 > h1): the old right shoulder meets the new flat part.
    if (a2 == b2) return s;
    const float x = fb1 + std::sqrt((h2 - h1) * inv_w2);
    if (x <= static_cast<float>(b2)) return x;
    const float fb2 = static_cast<float>(b2);
    return ((h2 + w2 * fb2 * fb2) - (h1 + w2 * fb1 * fb1)) * inv_2w2 / static_cast<float>(b2 - b1);
  }
  return s;
}

// Thesis Algorithm 6: each run of equal finite values is one element of the envelope.
template <bool kNearest>
void SegLine(float* f, int32_t* nn, int m, int e0, int n, float w2, Workspace& ws) {
  int* a = ws.va.data();
  int* b = ws.vb.data();
  float* h = ws.h.data();
  float* z = ws.z.data();
  int32_t* na = ws.na.data();
  int32_t* nb = ws.nb.data();
  const float inv_w2 = 1.0F / w2;
  const float inv_2w2 = 0.5F / w2;
  int k = -1;
  for (int t = 0; t < m; ++t) {
    const float ft = f[t];
    if (!(ft < kInf)) continue;
    const int a2 = t;
    while (t + 1 < m && f[t + 1] == ft) ++t;
    const int b2 = t;
    float s = -kInf;
    if (k >= 0) {
      while (true) {
        s = Cross(a[k], b[k], h[k], a2, b2, ft, w2, inv_w2, inv_2w2);
        if (s > z[k]) break;
        --k;
      }
    }
    ++k;
    a[k] = a2;
    b[k] = b2;
    h[k] = ft;
    z[k] = s;
    if constexpr (kNearest) {
      na[k] = nn[a2];
      nb[k] = nn[b2];
    }
  }
  z[k + 1] = kInf;
  int j = 0;
  for (int q = e0; q < e0 + n; ++q) {
    const float fq = static_cast<float>(q);
    while (z[j + 1] < fq) ++j;
    if (q < a[j]) {
      const float d = static_cast<float>(a[j] - q);
      f[q] = h[j] + w2 * d * d;
      if constexpr (kNearest) nn[q] = na[j];
    } else if (q > b[j]) {
      const float d = static_cast<float>(q - b[j]);
      f[q] = h[j] + w2 * d * d;
      if constexpr (kNearest) nn[q] = nb[j];
    }  // else inside the run: f[q] is already h[j] and nn[q] its own nearest.
  }
}

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "FirstNonzero/LastNonzero");

// Index of the first / last nonzero byte of p[0, n), -1 if none; 8 bytes at a time.
inline int FirstNonzero(const uint8_t* p, int n) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    if (w != 0) return i + __builtin_ctzll(w) / 8;  // little-endian: lowest byte first
  }
  for (; i < n; ++i) {
    if (p[i] != 0) return i;
  }
  return -1;
}

inline int LastNonzero(const uint8_t* p, int n) {
  int i = n;
  for (; i >= 8; i -= 8) {
    uint64_t w;
    std::memcpy(&w, p + i - 8, 8);
    if (w != 0) return i - 1 - __builtin_clzll(w) / 8;
  }
  for (--i; i >= 0; --i) {
    if (p[i] != 0) return i;
  }
  return -1;
}

// Two sweeps along a contiguous line of obstacle flags. Returns true if the line has one.
template <bool kNearest>
bool ScanLine(const uint8_t* obs, float* d2, int32_t* near, const Axis& ax, int32_t base,
              int* pos) {
  const int n = ax.n;
  const int first = FirstNonzero(obs, n);
  if (first < 0) {
    std::fill(d2, d2 + n, kInf);
    if constexpr (kNearest) std::fill(near, near + n, -1);
    return false;
  }
  const int last = LastNonzero(obs, n);
  int p = ax.periodic ? last - n : -kFar;
  for (int i = 0; i < n; ++i) {
    p = obs[i] != 0 ? i : p;
    pos[i] = p;
  }
  p = ax.periodic ? first + n : kFar;
  const float w2 = ax.w2;
  for (int i = n - 1; i >= 0; --i) {
    p = obs[i] != 0 ? i : p;
    const int dl = i - pos[i];
    const int dr = p - i;
    const int d = std::min(dl, dr);
    const auto fd = static_cast<float>(d);  // no int overflow on lines longer than 46340
    d2[i] = w2 * (fd * fd);
    if constexpr (kNearest) {
      int src = dr < dl ? p : pos[i];
      src = src < 0 ? src + n : (src >= n ? src - n : src);
      near[i] = base + src;
    }
  }
  return true;
}

// kDirect kernel: out[q][l] = min_p in[p][l] + d2(q, p) for kBlock interleaved lines. The
// candidates p come in increasing d2 (order_p/order_d2), and the scan stops once d2 alone
// reaches the largest current minimum over the lanes (values are >= 0, so nothing can improve).
// Branch-free over lanes, so it vectorises; cloned for AVX-512/AVX2 with a baseline fallback.
// (No clones under sanitizers: instrumented ifunc resolvers run before the runtime is set up.)
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
#define ILOT_EDT_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define ILOT_EDT_CLONES
#endif

// GCC vector extensions: one vector = the kBlock lanes (one zmm, two ymm or four xmm).
typedef float VecF __attribute__((vector_size(kBlock * sizeof(float))));
typedef int32_t VecI __attribute__((vector_size(kBlock * sizeof(int32_t))));

#define ILOT_EDT_LOAD(T, v, p) \
  T v;                         \
  std::memcpy(&(v), (p), sizeof(T))

#define ILOT_EDT_HMAX(w, v)                                                                     \
  do {                                                                                          \
    VecF m_ = (v);                                                                              \
    VecF s_ =                                                                                   \
        __builtin_shufflevector(m_, m_, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7);  \
    m_ = m_ > s_ ? m_ : s_;                                                                     \
    s_ = __builtin_shufflevector(m_, m_, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11); \
    m_ = m_ > s_ ? m_ : s_;                                                                     \
    s_ = __builtin_shufflevector(m_, m_, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13); \
    m_ = m_ > s_ ? m_ : s_;                                                                     \
    (w) = m_[0] > m_[1] ? m_[0] : m_[1];                                                        \
  } while (false)

#define ILOT_EDT_HMIN(w, v)                                                                     \
  do {                                                                                          \
    VecF m_ = (v);                                                                              \
    VecF s_ =                                                                                   \
        __builtin_shufflevector(m_, m_, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7);  \
    m_ = m_ < s_ ? m_ : s_;                                                                     \
    s_ = __builtin_shufflevector(m_, m_, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11); \
    m_ = m_ < s_ ? m_ : s_;                                                                     \
    s_ = __builtin_shufflevector(m_, m_, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13); \
    m_ = m_ < s_ ? m_ : s_;                                                                     \
    (w) = m_[0] < m_[1] ? m_[0] : m_[1];                                                        \
  } while (false)

static_assert(kBlock == 16, "the shuffles above assume 16 lanes");

// Copies the block (rows of `bw` lanes at stride S) into in[cell][lane], padding lanes with
// +inf, and returns kIdentity when the pass would be the identity: all +inf (nothing reachable yet)
// or all 0 (solid obstacle; a partial block never counts as that because of its padding).
#define ILOT_EDT_GATHER()                              \
  VecF lo_v = {};                                      \
  VecF hi_v = {};                                      \
  for (int l = 0; l < kBlock; ++l) lo_v[l] = kInf;     \
  for (int i = 0; i < n; ++i) {                        \
    const float* row = src + i * S;                    \
    float* dst = in + i * kBlock;                      \
    if (bw == kBlock) {                                \
      std::memcpy(dst, row, sizeof(VecF));             \
    } else {                                           \
      for (int l = 0; l < bw; ++l) dst[l] = row[l];    \
      for (int l = bw; l < kBlock; ++l) dst[l] = kInf; \
    }                                                  \
    ILOT_EDT_LOAD(VecF, v, dst);                       \
    lo_v = v < lo_v ? v : lo_v;                        \
    hi_v = v > hi_v ? v : hi_v;                        \
  }                                                    \
  float lo = kInf;                                     \
  float hi = 0.0F;                                     \
  for (int l = 0; l < kBlock; ++l) {                   \
    lo = lo_v[l] < lo ? lo_v[l] : lo;                  \
    hi = hi_v[l] > hi ? hi_v[l] : hi;                  \
  }                                                    \
  if (lo == kInf || hi == 0.0F) return kIdentity

// Returns kIdentity (nothing to do), kDone, or kGaveUp once more than `budget` candidates were
// tried in total; the rows already written are then restored from `in` so that the envelope
// pass can take over the block (the squared-distance min-plus is not idempotent: its input
// must be the original).
enum DirectResult { kIdentity, kDone, kGaveUp };

ILOT_EDT_CLONES
int DirectBlock(float* __restrict src, int64_t S, int bw, int n, float* __restrict in,
                const int* __restrict order_p, const float* __restrict order_d2, int64_t budget) {
  ILOT_EDT_GATHER();
  int64_t tried = 0;
  for (int q = 0; q < n; ++q) {
    const int* op = order_p + q * n;
    const float* od = order_d2 + q * n;
    ILOT_EDT_LOAD(VecF, best, in + op[0] * kBlock);  // d2 = 0: the cell itself
    float worst = kInf;
    int k = 1;
    for (; k < n; ++k) {
      const float c = od[k];
      if (c >= worst) break;
      ILOT_EDT_LOAD(VecF, row, in + op[k] * kBlock);
      const VecF v = row + c;
      best = v < best ? v : best;
      if ((k & 1) == 0) ILOT_EDT_HMAX(worst, best);
    }
    float* out = src + q * S;
    if (bw == kBlock) {
      std::memcpy(out, &best, sizeof(best));
    } else {
      for (int l = 0; l < bw; ++l) out[l] = best[l];
    }
    tried += k;
    if (tried > budget) {
      for (int i = 0; i <= q; ++i) {
        for (int l = 0; l < bw; ++l) src[i * S + l] = in[i * kBlock + l];
      }
      return kGaveUp;
    }
  }
  return kDone;
}

ILOT_EDT_CLONES
int DirectBlockNearest(float* __restrict src, int32_t* __restrict nsrc, int64_t S, int bw, int n,
                       float* __restrict in, int32_t* __restrict nin, const int* __restrict order_p,
                       const float* __restrict order_d2, int64_t budget) {
  ILOT_EDT_GATHER();
  int64_t tried = 0;
  for (int i = 0; i < n; ++i) {
    std::copy(nsrc + i * S, nsrc + i * S + bw, nin + i * kBlock);
    std::fill(nin + i * kBlock + bw, nin + (i + 1) * kBlock, -1);
  }
  for (int q = 0; q < n; ++q) {
    const int* op = order_p + q * n;
    const float* od = order_d2 + q * n;
    ILOT_EDT_LOAD(VecF, best, in + op[0] * kBlock);
    ILOT_EDT_LOAD(VecI, arg, nin + op[0] * kBlock);
    float worst = kInf;
    int k = 1;
    for (; k < n; ++k) {
      const float c = od[k];
      if (c >= worst) break;
      ILOT_EDT_LOAD(VecF, row, in + op[k] * kBlock);
      ILOT_EDT_LOAD(VecI, nrow, nin + op[k] * kBlock);
      const VecF v = row + c;
      const VecI lt = v < best;
      best = lt ? v : best;
      arg = lt ? nrow : arg;
      if ((k & 1) == 0) ILOT_EDT_HMAX(worst, best);
    }
    for (int l = 0; l < bw; ++l) {
      src[q * S + l] = best[l];
      nsrc[q * S + l] = arg[l];
    }
    tried += k;
    if (tried > budget) {
      for (int i = 0; i <= q; ++i) {
        for (int l = 0; l < bw; ++l) {
          src[i * S + l] = in[i * kBlock + l];
          nsrc[i * S + l] = nin[i * kBlock + l];
        }
      }
      return kGaveUp;
    }
  }
  return kDone;
}

// kDirect along one contiguous line (the row pass of a 2-D grid), kBlock consecutive cells at a
// time: out[q] = min_r g[q -+ r] + w2 r^2 for r = 0, 1, ... until w2 r^2 reaches the largest
// current minimum of the block. g[-n, 2n + kBlock) is readable: +inf outside [0, n), or copies
// of the line on a wrapping axis. n >= kBlock (the last block is shifted back to end at n,
// recomputing a few cells). A block takes about max_q sqrt(out[q] / w2) + 2 radius steps.
ILOT_EDT_CLONES
void RowDirect(const float* __restrict g, float* __restrict out, int n, float w2) {
  for (int q0 = 0; q0 < n; q0 += kBlock) {
    const int q = std::min(q0, n - kBlock);
    ILOT_EDT_LOAD(VecF, best, g + q);
    float worst;
    ILOT_EDT_HMAX(worst, best);
    int r = 1;
    for (; r < n; ++r) {
      const auto fr = static_cast<float>(r);  // fr * fr rounds r^2 once, like float(r * r)
      const float c = w2 * (fr * fr);
      if (c >= worst) break;
      ILOT_EDT_LOAD(VecF, left, g + q - r);
      ILOT_EDT_LOAD(VecF, right, g + q + r);
      const VecF vl = left + c;
      const VecF vr = right + c;
      best = vl < best ? vl : best;
      best = vr < best ? vr : best;
      if ((r & 1) == 0) ILOT_EDT_HMAX(worst, best);
    }
    std::memcpy(out + q, &best, sizeof(best));
  }
}

// The same with the nearest-obstacle indices (ng padded like g; the padding is never chosen).
ILOT_EDT_CLONES
void RowDirectNearest(const float* __restrict g, const int32_t* __restrict ng,
                      float* __restrict out, int32_t* __restrict nout, int n, float w2) {
  for (int q0 = 0; q0 < n; q0 += kBlock) {
    const int q = std::min(q0, n - kBlock);
    ILOT_EDT_LOAD(VecF, best, g + q);
    ILOT_EDT_LOAD(VecI, arg, ng + q);
    float worst;
    ILOT_EDT_HMAX(worst, best);
    int r = 1;
    for (; r < n; ++r) {
      const auto fr = static_cast<float>(r);  // fr * fr rounds r^2 once, like float(r * r)
      const float c = w2 * (fr * fr);
      if (c >= worst) break;
      ILOT_EDT_LOAD(VecF, left, g + q - r);
      ILOT_EDT_LOAD(VecF, right, g + q + r);
      ILOT_EDT_LOAD(VecI, nleft, ng + q - r);
      ILOT_EDT_LOAD(VecI, nright, ng + q + r);
      const VecF vl = left + c;
      const VecF vr = right + c;
      const VecI ltl = vl < best;
      best = ltl ? vl : best;
      arg = ltl ? nleft : arg;
      const VecI ltr = vr < best;
      best = ltr ? vr : best;
      arg = ltr ? nright : arg;
      if ((r & 1) == 0) ILOT_EDT_HMAX(worst, best);
    }
    std::memcpy(out + q, &best, sizeof(best));
    std::memcpy(nout + q, &arg, sizeof(arg));
  }
}

// What the row pass needs to know of a line before choosing its kernel (n >= kBlock): its
// smallest and largest value, how many neighbouring cells differ (about the number of runs the
// segment kernel would see), and an upper bound of the radius steps RowDirect would take: the
// distance of a cell of block b is at most u_b = min over blocks c of (sqrt(min_c g / w2) +
// kBlock - 1 + kBlock |b - c|) (via the smallest value of block c; sqrt(a + x^2) <= sqrt(a) + x),
// two short sweeps over the block minima.
struct RowProfile {
  float lo = kInf;
  float hi = 0.0F;
  int changes = 0;
  int64_t direct_steps = 0;
};

ILOT_EDT_CLONES
RowProfile ProfileRow(const float* __restrict f, int n, float inv_w2, float* __restrict u) {
  RowProfile p;
  const int blocks = (n + kBlock - 1) / kBlock;
  VecF vlo = VecF{} + kInf;
  VecF vhi = VecF{};
  for (int b = 0; b < blocks; ++b) {
    ILOT_EDT_LOAD(VecF, v, f + std::min(b * kBlock, n - kBlock));
    vlo = v < vlo ? v : vlo;
    vhi = v > vhi ? v : vhi;
    float m;
    ILOT_EDT_HMIN(m, v);
    u[b] = m == kInf ? kInf : std::sqrt(m * inv_w2) + static_cast<float>(kBlock - 1);
  }
  ILOT_EDT_HMIN(p.lo, vlo);
  ILOT_EDT_HMAX(p.hi, vhi);
  VecI vchg = VecI{};
  int q = 0;
  for (; q + kBlock < n; q += kBlock) {
    ILOT_EDT_LOAD(VecF, a, f + q);
    ILOT_EDT_LOAD(VecF, b, f + q + 1);
    vchg -= a != b;
  }
  for (int l = 0; l < kBlock; ++l) p.changes += vchg[l];
  for (; q + 1 < n; ++q) p.changes += f[q] != f[q + 1] ? 1 : 0;
  const auto step = static_cast<float>(kBlock);
  for (int b = 1; b < blocks; ++b) u[b] = std::min(u[b], u[b - 1] + step);
  for (int b = blocks - 2; b >= 0; --b) u[b] = std::min(u[b], u[b + 1] + step);
  const auto cap = static_cast<float>(n);
  float steps = 0.0F;
  for (int b = 0; b < blocks; ++b) steps += std::min(u[b], cap) + 2.0F;
  p.direct_steps = static_cast<int64_t>(steps);
  return p;
}

#undef ILOT_EDT_GATHER

// One strided pass of axis `ax` over the lines starting at base + j, j in [j0, j1), for every
// outer block o in [0, outer): line start = base + o * n * stride + j.
template <bool kNearest>
void StridedPassEnvelope(float* d2, int32_t* near, const Axis& ax, int64_t base, int64_t outer,
                         int64_t j0, int64_t j1, Workspace& ws) {
  const int n = ax.n;
  const int m = ax.ext;
  const int e0 = ax.half;
  const int64_t S = ax.stride;
  const bool segments = ax.alg == Algorithm::kSegments;
  float* buf = ws.f.data();
  int32_t* nbuf = ws.nn.data();
  for (int64_t o = 0; o < outer; ++o) {
    const int64_t obase = base + o * n * S;
    for (int64_t j = j0; j < j1; j += kBlock) {
      const int bw = static_cast<int>(std::min<int64_t>(kBlock, j1 - j));
      float* src = d2 + obase + j;
      // Gather (transpose) bw lines into buf[l * m + e0 + i].
      for (int i = 0; i < n; ++i) {
        const float* row = src + i * S;
        for (int l = 0; l < bw; ++l) buf[l * m + e0 + i] = row[l];
      }
      if constexpr (kNearest) {
        const int32_t* nsrc = near + obase + j;
        for (int i = 0; i < n; ++i) {
          const int32_t* row = nsrc + i * S;
          for (int l = 0; l < bw; ++l) nbuf[l * m + e0 + i] = row[l];
        }
      }
      bool any = false;
      for (int l = 0; l < bw; ++l) {
        float* line = buf + l * m;
        int32_t* nline = nbuf + l * m;
        float lo = kInf;
        float hi = 0.0F;
        for (int i = e0; i < e0 + n; ++i) {
          lo = std::min(lo, line[i]);
          hi = std::max(hi, line[i]);
        }
        // All +inf (nothing reachable yet) or all 0 (solid obstacle): the pass is the identity.
        if (lo == kInf || hi == 0.0F) continue;
        any = true;
        if (ax.periodic) {
          std::copy(line + n, line + e0 + n, line);            // cells n-half .. n-1 before 0
          std::copy(line + e0, line + 2 * e0, line + e0 + n);  // cells 0 .. half-1 after n-1
          if constexpr (kNearest) {
            std::copy(nline + n, nline + e0 + n, nline);
            std::copy(nline + e0, nline + 2 * e0, nline + e0 + n);
          }
        }
        if (segments) {
          SegLine<kNearest>(line, nline, m, e0, n, ax.w2, ws);
        } else {
          FhLine<kNearest>(line, nline, m, e0, n, ax.w2, ws);
        }
      }
      if (!any) continue;
      for (int i = 0; i < n; ++i) {
        float* row = src + i * S;
        for (int l = 0; l < bw; ++l) row[l] = buf[l * m + e0 + i];
      }
      if constexpr (kNearest) {
        int32_t* nsrc = near + obase + j;
        for (int i = 0; i < n; ++i) {
          int32_t* row = nsrc + i * S;
          for (int l = 0; l < bw; ++l) row[l] = nbuf[l * m + e0 + i];
        }
      }
    }
  }
}

template <bool kNearest>
void StridedPassDirect(float* d2, int32_t* near, const Axis& ax, int64_t base, int64_t outer,
                       int64_t j0, int64_t j1, Workspace& ws) {
  const int n = ax.n;
  const int64_t S = ax.stride;
  const int64_t budget =
      ax.direct_budget < 0 ? std::numeric_limits<int64_t>::max() : ax.direct_budget * n;
  // After a block gave up, the next few neighbouring blocks (likely alike) go straight to FH.
  int envelope_next = 0;
  for (int64_t o = 0; o < outer; ++o) {
    const int64_t obase = base + o * n * S;
    for (int64_t j = j0; j < j1; j += kBlock) {
      const int bw = static_cast<int>(std::min<int64_t>(kBlock, j1 - j));
      if (envelope_next > 0) {
        --envelope_next;
        StridedPassEnvelope<kNearest>(d2, near, ax, obase, 1, j, j + bw, ws);
        continue;
      }
      int r;
      if constexpr (kNearest) {
        r = DirectBlockNearest(d2 + obase + j, near + obase + j, S, bw, n, ws.din.data(),
                               ws.dnin.data(), ax.order_p.data(), ax.order_d2.data(), budget);
      } else {
        r = DirectBlock(d2 + obase + j, S, bw, n, ws.din.data(), ax.order_p.data(),
                        ax.order_d2.data(), budget);
      }
      if (r == kGaveUp) {
        StridedPassEnvelope<kNearest>(d2, near, ax, obase, 1, j, j + bw, ws);
        envelope_next = 7;
      }
    }
  }
}

template <bool kNearest>
void StridedPass(float* d2, int32_t* near, const Axis& ax, int64_t base, int64_t outer, int64_t j0,
                 int64_t j1, Workspace& ws) {
  if (ax.alg == Algorithm::kDirect) {
    StridedPassDirect<kNearest>(d2, near, ax, base, outer, j0, j1, ws);
  } else {
    StridedPassEnvelope<kNearest>(d2, near, ax, base, outer, j0, j1, ws);
  }
}

struct MapRef {
  const uint8_t* obstacle = nullptr;
  float* d2 = nullptr;
  int32_t* nearest = nullptr;  // null: not requested
};

// Phase 1 on slab `i0` of axis 0 (or the whole grid for rank 1): the scan along the last axis,
// then the strided passes of axes rank-2 .. 1.
template <bool kNearest>
void SlabPasses(const Plan& plan, const MapRef& map, int64_t slab_begin, int64_t slab_cells,
                Workspace& ws) {
  const Axis& last = plan.axes.back();
  bool any = false;
  for (int64_t off = slab_begin; off < slab_begin + slab_cells; off += last.n) {
    any |=
        ScanLine<kNearest>(map.obstacle + off, map.d2 + off, kNearest ? map.nearest + off : nullptr,
                           last, static_cast<int32_t>(off), ws.pos.data());
  }
  if (!any) return;  // no obstacle in the slab: everything stays +inf for these axes
  for (int a = plan.rank - 2; a >= 1; --a) {
    const Axis& ax = plan.axes[static_cast<size_t>(a)];
    const int64_t outer = slab_cells / (ax.n * ax.stride);
    StridedPass<kNearest>(map.d2, map.nearest, ax, slab_begin, outer, 0, ax.stride, ws);
  }
}

// True when the machine already has more runnable threads than cores (1-minute load average,
// checked at most every 250 ms). Then a helper rarely runs alongside the caller, and the barrier
// between the passes costs whole time slices: on a 2-core machine under load 10, 2 threads took
// 1.4-2x the time of 1 (`ilot-bench edt`, 2-D and 4-D cases).
bool MachineBusy() {
  static std::atomic<int64_t> next_check_ns{0};
  static std::atomic<bool> busy{false};
  const int64_t now = util::RealClock::Instance().MonotonicNs();  // a sampling interval only
  if (now >= next_check_ns.load(std::memory_order_relaxed)) {
    next_check_ns.store(now + 250'000'000, std::memory_order_relaxed);
    double load[1] = {0.0};
    const double cores = std::max(1U, std::thread::hardware_concurrency());
    busy.store(::getloadavg(load, 1) == 1 && load[0] > cores + 1.0, std::memory_order_relaxed);
  }
  return busy.load(std::memory_order_relaxed);
}

int ThreadCount(const Options& options) {
  int t = options.threads;
  if (t <= 0) t = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  if (t > 1 && options.adapt_to_load && MachineBusy()) return 1;
  return std::min(t, 64);
}

// Two phases of work units; every unit of phase 2 may start only when all of phase 1 is done.
// Units are claimed with atomic counters, so a helper thread that starts late (the machine is
// busy) simply finds nothing left: the caller never waits for a thread that has not claimed
// work, only for claimed units. The job lives in a shared_ptr so such a late helper may still
// look at the counters after the caller has returned; `run` is only called for claimed units.
struct Job {
  std::function<void(int phase, int64_t unit, Workspace& ws)> run;
  int max_ext = 1;
  int64_t units[2] = {0, 0};
  std::atomic<int64_t> next[2] = {0, 0};
  std::atomic<int64_t> done[2] = {0, 0};
};

Workspace& ThreadWorkspace(int max_ext) {
  thread_local std::unique_ptr<Workspace> ws;
  if (!ws || static_cast<int>(ws->pos.size()) < max_ext) ws = std::make_unique<Workspace>(max_ext);
  return *ws;
}

void WaitFor(const std::atomic<int64_t>& counter, int64_t value) {
  for (int spin = 0; counter.load(std::memory_order_acquire) < value; ++spin) {
    if (spin > 64) std::this_thread::yield();
  }
}

void Work(Job& job) {
  Workspace& ws = ThreadWorkspace(job.max_ext);
  for (int phase = 0; phase < 2; ++phase) {
    if (phase == 1) {
      // Wait for phase 0 BEFORE claiming a unit of phase 1: a thread that claimed one and then
      // waited (yielding) could be descheduled on a busy machine while holding it, and the
      // caller would wait a whole time slice for it.
      if (job.next[1].load(std::memory_order_relaxed) >= job.units[1]) return;
      WaitFor(job.done[0], job.units[0]);
    }
    for (int64_t u;
         (u = job.next[phase].fetch_add(1, std::memory_order_relaxed)) < job.units[phase];) {
      job.run(phase, u, ws);
      job.done[phase].fetch_add(1, std::memory_order_acq_rel);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 2-D grids with a non-periodic axis 0 (images, planar C-spaces): phase 1 is a two-sweep scan
// DOWN the columns, vectorised across a chunk of neighbouring columns (every access is
// row-contiguous, no gather), phase 2 the exact 1-D pass along the contiguous rows, in place:
// FH, segments, or (kAuto, kDirect) the row-direct SIMD kernel with a budget that hands an
// expensive row to FH.

// Column scan of columns [j0, j1) (j1 - j0 <= kColumnChunk) of a grid of rows of `w` cells:
// down the rows, last = the row of the last obstacle at or above (-kFar: none), kept as the
// distance i - last in d2 (or, with nearest, as that row in `near`); then up the rows, last =
// the next obstacle at or below (kFar: none), and the nearer of the two (the upper on a tie).
// kBlock columns at a time in vector registers (explicitly: GCC does not if-convert the
// selects of the plain loop), the remaining columns one by one.
typedef uint8_t VecB __attribute__((vector_size(kBlock)));

ILOT_EDT_CLONES
void ColumnScanDist(const uint8_t* __restrict obs, float* __restrict d2, int n, int64_t w,
                    int64_t j0, int cw, float w2, int* __restrict last) {
  const int vec_end = cw / kBlock * kBlock;
  const VecI none_below = VecI{} + kFar;
  for (int l = 0; l < cw; ++l) last[l] = -kFar;
  for (int i = 0; i < n; ++i) {
    const uint8_t* o = obs + i * w + j0;
    float* d = d2 + i * w + j0;
    const VecI vi = VecI{} + i;
    for (int l = 0; l < vec_end; l += kBlock) {
      ILOT_EDT_LOAD(VecB, ob, o + l);
      ILOT_EDT_LOAD(VecI, prev, last + l);
      const VecI p = __builtin_convertvector(ob, VecI) != 0 ? vi : prev;
      std::memcpy(last + l, &p, sizeof(p));
      const VecF dist = __builtin_convertvector(vi - p, VecF);
      std::memcpy(d + l, &dist, sizeof(dist));
    }
    for (int l = vec_end; l < cw; ++l) {
      if (o[l] != 0) last[l] = i;
      d[l] = static_cast<float>(i - last[l]);
    }
  }
  for (int l = 0; l < cw; ++l) last[l] = kFar;
  for (int i = n - 1; i >= 0; --i) {
    const uint8_t* o = obs + i * w + j0;
    float* d = d2 + i * w + j0;
    const VecI vi = VecI{} + i;
    for (int l = 0; l < vec_end; l += kBlock) {
      ILOT_EDT_LOAD(VecB, ob, o + l);
      ILOT_EDT_LOAD(VecI, prev, last + l);
      ILOT_EDT_LOAD(VecF, upf, d + l);
      const VecI p = __builtin_convertvector(ob, VecI) != 0 ? vi : prev;
      std::memcpy(last + l, &p, sizeof(p));
      const VecI up = __builtin_convertvector(upf, VecI);
      const VecI down = p - vi;
      const VecI dd = up < down ? up : down;
      const VecI cap = VecI{} + (1 << 24);  // exact in float; >= kFar / 2 means none
      const VecI dc = dd < cap ? dd : cap;
      const VecF df = __builtin_convertvector(dc, VecF);
      const VecF sq = w2 * (df * df);  // d^2 rounded once, as w2 * float(d * d) would
      const VecF inf = VecF{} + kInf;
      const VecF res = dd >= none_below / 2 ? inf : sq;
      std::memcpy(d + l, &res, sizeof(res));
    }
    for (int l = vec_end; l < cw; ++l) {
      if (o[l] != 0) last[l] = i;
      const int dd = std::min(static_cast<int>(d[l]), last[l] - i);
      const auto df = static_cast<float>(dd);
      d[l] = dd >= kFar / 2 ? kInf : w2 * (df * df);
    }
  }
}

ILOT_EDT_CLONES
void ColumnScanNearest(const uint8_t* __restrict obs, float* __restrict d2,
                       int32_t* __restrict near, int n, int64_t w, int64_t j0, int cw, float w2,
                       int* __restrict last) {
  const int vec_end = cw / kBlock * kBlock;
  const auto wi = static_cast<int32_t>(w);
  VecI lane{};
  for (int l = 0; l < kBlock; ++l) lane[l] = l;
  for (int l = 0; l < cw; ++l) last[l] = -kFar;
  for (int i = 0; i < n; ++i) {
    const uint8_t* o = obs + i * w + j0;
    int32_t* nr = near + i * w + j0;
    const VecI vi = VecI{} + i;
    for (int l = 0; l < vec_end; l += kBlock) {
      ILOT_EDT_LOAD(VecB, ob, o + l);
      ILOT_EDT_LOAD(VecI, prev, last + l);
      const VecI p = __builtin_convertvector(ob, VecI) != 0 ? vi : prev;
      std::memcpy(last + l, &p, sizeof(p));
      std::memcpy(nr + l, &p, sizeof(p));
    }
    for (int l = vec_end; l < cw; ++l) {
      if (o[l] != 0) last[l] = i;
      nr[l] = last[l];
    }
  }
  for (int l = 0; l < cw; ++l) last[l] = kFar;
  for (int i = n - 1; i >= 0; --i) {
    const uint8_t* o = obs + i * w + j0;
    float* d = d2 + i * w + j0;
    int32_t* nr = near + i * w + j0;
    const VecI vi = VecI{} + i;
    for (int l = 0; l < vec_end; l += kBlock) {
      ILOT_EDT_LOAD(VecB, ob, o + l);
      ILOT_EDT_LOAD(VecI, prev, last + l);
      ILOT_EDT_LOAD(VecI, above, nr + l);
      const VecI p = __builtin_convertvector(ob, VecI) != 0 ? vi : prev;
      std::memcpy(last + l, &p, sizeof(p));
      const VecI up = vi - above;
      const VecI down = p - vi;
      const VecI dd = up < down ? up : down;
      const VecI cap = VecI{} + (1 << 24);
      const VecI dc = dd < cap ? dd : cap;
      const VecF df = __builtin_convertvector(dc, VecF);
      const VecF sq = w2 * (df * df);
      const VecI none = dd >= (VecI{} + kFar / 2);
      const VecF inf = VecF{} + kInf;
      const VecF res = none ? inf : sq;
      std::memcpy(d + l, &res, sizeof(res));
      // The row of the nearer one; 0 when there is none (no overflow), then -1.
      const VecI src = none ? VecI{} : (down < up ? p : above);
      const VecI idx = none ? VecI{} - 1 : src * wi + (static_cast<int32_t>(j0) + l) + lane;
      std::memcpy(nr + l, &idx, sizeof(idx));
    }
    for (int l = vec_end; l < cw; ++l) {
      if (o[l] != 0) last[l] = i;
      const int up = i - nr[l];
      const int down = last[l] - i;
      const int dd = std::min(up, down);
      if (dd >= kFar / 2) {
        d[l] = kInf;
        nr[l] = -1;
        continue;
      }
      const auto df = static_cast<float>(dd);
      d[l] = w2 * (df * df);
      nr[l] = (down < up ? last[l] : nr[l]) * wi + static_cast<int32_t>(j0) + l;
    }
  }
}

template <bool kNearest>
void ColumnScan(const uint8_t* obs, float* d2, int32_t* near, const Axis& ax, int64_t w, int64_t j0,
                int64_t j1, int* last) {
  const int cw = static_cast<int>(j1 - j0);
  if constexpr (kNearest) {
    ColumnScanNearest(obs, d2, near, ax.n, w, j0, cw, ax.w2, last);
  } else {
    ColumnScanDist(obs, d2, ax.n, w, j0, cw, ax.w2, last);
  }
}

// Row pass over rows [r0, r1) of axis-1 lines (n cells each, contiguous), in place. kAuto
// (choose_per_row) picks per row from ProfileRow and the cost model above: the direct kernel
// when its step bound is the cheapest, else segments or FH, whichever is estimated cheaper.
template <bool kNearest>
void RowPass(float* d2, int32_t* near, const Axis& ax, int64_t r0, int64_t r1, Workspace& ws) {
  const int n = ax.n;
  const float w2 = ax.w2;
  const bool choose = ax.choose_per_row;
  const bool can_direct = n >= kBlock && (ax.alg == Algorithm::kDirect || choose);
  float* g = ws.row.data() + n;
  int32_t* ng = ws.nrow.data() + n;
  if (can_direct && !ax.periodic) {
    std::fill(g - n, g, kInf);
    std::fill(g + n, g + 2 * n + kBlock, kInf);
    if constexpr (kNearest) {
      std::fill(ng - n, ng, -1);
      std::fill(ng + n, ng + 2 * n + kBlock, -1);
    }
  }
  for (int64_t r = r0; r < r1; ++r) {
    float* f = d2 + r * n;
    int32_t* nn = kNearest ? near + r * n : nullptr;
    RowProfile prof;
    if (n >= kBlock) {
      prof = ProfileRow(f, n, 1.0F / w2, ws.key.data());
    } else {
      for (int i = 0; i < n; ++i) {
        prof.lo = std::min(prof.lo, f[i]);
        prof.hi = std::max(prof.hi, f[i]);
      }
    }
    // All +inf (no obstacle anywhere) or all 0 (a row of obstacles): the pass is the identity.
    if (prof.lo == kInf || prof.hi == 0.0F) continue;
    Algorithm alg = ax.alg;
    if (choose) {
      // Costs in radius steps of the direct kernel (about 5 ns on a 16-cell block; FH costs ~3
      // per cell, segments ~1 per cell plus ~4 per run).
      const int64_t fh = kFhStepsPerCell * n;
      const int64_t seg = kSegStepsPerCell * n + kSegStepsPerRun * prof.changes;
      alg = can_direct && prof.direct_steps <= std::min(fh, seg) ? Algorithm::kDirect
            : seg < fh                                           ? Algorithm::kSegments
                                                                 : Algorithm::kFelzenszwalb;
    }
    if (alg == Algorithm::kDirect && can_direct) {
      // A wrapping row is padded with its own copies: the direct kernel meets every cell first
      // at its minimum-image distance (r <= n / 2), and later images only cost more.
      std::copy(f, f + n, g);
      if (ax.periodic) {
        std::copy(f, f + n, g - n);
        std::copy(f, f + n, g + n);
        std::copy(f, f + kBlock, g + 2 * n);
      }
      if constexpr (kNearest) {
        std::copy(nn, nn + n, ng);
        if (ax.periodic) {
          std::copy(nn, nn + n, ng - n);
          std::copy(nn, nn + n, ng + n);
          std::copy(nn, nn + kBlock, ng + 2 * n);
        }
        RowDirectNearest(g, ng, f, nn, n, w2);
      } else {
        RowDirect(g, f, n, w2);
      }
      continue;
    }
    if (ax.periodic) {
      // The line unrolled to [-half, n + half) in the envelope buffer (see the file comment).
      float* line = ws.f.data();
      int32_t* nline = ws.nn.data();
      const int e0 = ax.half;
      std::copy(f, f + n, line + e0);
      std::copy(f + n - e0, f + n, line);
      std::copy(f, f + e0, line + e0 + n);
      if constexpr (kNearest) {
        std::copy(nn, nn + n, nline + e0);
        std::copy(nn + n - e0, nn + n, nline);
        std::copy(nn, nn + e0, nline + e0 + n);
      }
      if (alg == Algorithm::kSegments) {
        SegLine<kNearest>(line, nline, ax.ext, e0, n, w2, ws);
      } else {
        FhLine<kNearest>(line, nline, ax.ext, e0, n, w2, ws);
      }
      std::copy(line + e0, line + e0 + n, f);
      if constexpr (kNearest) std::copy(nline + e0, nline + e0 + n, nn);
      continue;
    }
    if (alg == Algorithm::kSegments) {
      SegLine<kNearest>(f, nn, n, 0, n, w2, ws);
    } else {
      FhLine<kNearest>(f, nn, n, 0, n, w2, ws);
    }
  }
}

#undef ILOT_EDT_LOAD
#undef ILOT_EDT_HMAX
#undef ILOT_EDT_HMIN

template <bool kNearest, class Finish>
void RunPlan2d(const Plan& plan, std::span<const MapRef> maps, int threads, const Finish& finish) {
  const Axis& a0 = plan.axes[0];
  const Axis& a1 = plan.axes[1];
  const int64_t w = a1.n;
  const int64_t rows = a0.n;
  // Phase 1: chunks of columns (at least kColumnChunk / 2 wide unless the grid is narrower).
  const int64_t col_units = (w + kColumnChunk - 1) / kColumnChunk;
  const int64_t col_chunk = (w + col_units - 1) / col_units;
  // Phase 2: groups of rows of about kRowUnitCells cells.
  const int64_t row_group = std::max<int64_t>(1, kRowUnitCells / w);
  auto job = std::make_shared<Job>();
  job->max_ext = plan.max_ext;
  job->units[0] = col_units;
  job->units[1] = (rows + row_group - 1) / row_group;
  job->run = [&](int phase, int64_t u, Workspace& ws) {
    if (phase == 0) {
      const int64_t j0 = u * col_chunk;
      const int64_t j1 = std::min(w, j0 + col_chunk);
      for (const MapRef& map : maps) {
        ColumnScan<kNearest>(map.obstacle, map.d2, map.nearest, a0, w, j0, j1, ws.last.data());
      }
      return;
    }
    const int64_t r0 = u * row_group;
    const int64_t r1 = std::min(rows, r0 + row_group);
    for (const MapRef& map : maps) RowPass<kNearest>(map.d2, map.nearest, a1, r0, r1, ws);
    finish(r0 * w, (r1 - r0) * w);
  };
  // Threads only when each gets enough work to pay for the hand-over (~64k cells).
  const int64_t worth =
      std::max<int64_t>(1, plan.cells * static_cast<int64_t>(maps.size()) / 65536);
  const int helpers = static_cast<int>(std::min<int64_t>(
      {static_cast<int64_t>(threads) - 1, worth - 1, std::min(job->units[0], job->units[1]) - 1}));
  if (helpers > 0) util::PostToHelpers(helpers, [job] { Work(*job); });
  Work(*job);
  WaitFor(job->done[1], job->units[1]);
}

// Runs every pass for all `maps` and calls finish(begin, count) on each final contiguous run of
// cells (after the last pass of every map has produced it).
template <bool kNearest, class Finish>
void RunPlan(const Plan& plan, std::span<const MapRef> maps, int threads, const Finish& finish) {
  if (plan.two_d) {
    RunPlan2d<kNearest>(plan, maps, threads, finish);
    return;
  }
  if (plan.rank == 1) {
    Workspace& ws = ThreadWorkspace(plan.max_ext);
    for (const MapRef& map : maps) SlabPasses<kNearest>(plan, map, 0, plan.cells, ws);
    finish(0, plan.cells);
    return;
  }
  const Axis& a0 = plan.axes[0];
  const int64_t slab = a0.stride;  // cells per slab of axis 0
  const int64_t slabs = a0.n;
  // Group slabs so a unit of phase-1 work is at least ~2k cells.
  const int64_t group = std::max<int64_t>(1, 2048 / slab);
  // Phase 2: chunks of neighbouring lines of axis 0.
  int64_t chunk = std::max<int64_t>(kBlock, slab / (static_cast<int64_t>(threads) * 8));
  chunk = (chunk + kBlock - 1) / kBlock * kBlock;
  chunk = std::min<int64_t>(chunk, 512);

  auto job = std::make_shared<Job>();
  job->max_ext = plan.max_ext;
  job->units[0] = (slabs + group - 1) / group;
  job->units[1] = (slab + chunk - 1) / chunk;
  job->run = [&](int phase, int64_t u, Workspace& ws) {
    if (phase == 0) {
      const int64_t s0 = u * group;
      const int64_t s1 = std::min(slabs, s0 + group);
      for (const MapRef& map : maps) {
        for (int64_t s = s0; s < s1; ++s) SlabPasses<kNearest>(plan, map, s * slab, slab, ws);
      }
      return;
    }
    const int64_t j0 = u * chunk;
    const int64_t j1 = std::min(slab, j0 + chunk);
    for (const MapRef& map : maps) StridedPass<kNearest>(map.d2, map.nearest, a0, 0, 1, j0, j1, ws);
    for (int i = 0; i < a0.n; ++i) finish(i * slab + j0, j1 - j0);
  };
  const int helpers =
      static_cast<int>(std::min<int64_t>(threads - 1, std::max(job->units[0], job->units[1]) - 1));
  util::PostToHelpers(helpers, [job] { Work(*job); });
  Work(*job);
  // Wait for units claimed by helpers; then no helper will call job->run again.
  WaitFor(job->done[1], job->units[1]);
}

template <class Finish>
void Dispatch(const Plan& plan, std::span<const MapRef> maps, bool with_nearest, int threads,
              const Finish& finish) {
  if (with_nearest) {
    RunPlan<true>(plan, maps, threads, finish);
  } else {
    RunPlan<false>(plan, maps, threads, finish);
  }
}

absl::Status CheckSizes(const GridShape& shape, std::span<const uint8_t> obstacle, size_t out,
                        size_t nearest) {
  if (auto st = ValidateShape(shape); !st.ok()) return st;
  const auto cells = static_cast<size_t>(shape.Cells());
  if (obstacle.size() != cells || out != cells || (nearest != 0 && nearest != cells)) {
    return absl::InvalidArgumentError(absl::StrCat("edt: size mismatch: shape has ", cells,
                                                   " cells, obstacle ", obstacle.size(),
                                                   ", output ", out, ", nearest ", nearest));
  }
  return absl::OkStatus();
}

}  // namespace

int64_t GridShape::Cells() const {
  int64_t n = 1;
  for (const int d : dims) n *= d;
  return n;
}

absl::Status ValidateShape(const GridShape& shape) {
  const int rank = shape.Rank();
  if (rank < 1 || rank > kMaxDims) {
    return absl::InvalidArgumentError(
        absl::StrCat("edt: rank ", rank, " not supported (1..", kMaxDims, ")"));
  }
  int64_t cells = 1;
  for (const int d : shape.dims) {
    if (d < 1) return absl::InvalidArgumentError(absl::StrCat("edt: dimension ", d, " < 1"));
    cells *= d;
    if (cells > std::numeric_limits<int32_t>::max()) {
      return absl::InvalidArgumentError("edt: more than 2^31-1 cells");
    }
  }
  if (!shape.periodic.empty() && static_cast<int>(shape.periodic.size()) != rank) {
    return absl::InvalidArgumentError(
        absl::StrCat("edt: ", shape.periodic.size(), " periodic flags for rank ", rank));
  }
  if (!shape.weights.empty()) {
    if (static_cast<int>(shape.weights.size()) != rank) {
      return absl::InvalidArgumentError(
          absl::StrCat("edt: ", shape.weights.size(), " weights for rank ", rank));
    }
    for (const float w : shape.weights) {
      if (!(w > 0.0F) || !std::isfinite(w)) {
        return absl::InvalidArgumentError(absl::StrCat("edt: weight ", w, " must be > 0"));
      }
    }
  }
  return absl::OkStatus();
}

// From `ilot-bench edt` (AVX-512 EPYC, 1 thread): the direct SIMD kernel is 2.5-4x faster than
// FH on every C-space-like axis (16..96 cells) and on 1024-cell image columns of random pixels
// and thin lines; it loses on large empty regions (disks, filled squares: its worst case is
// O(n^2)), where the per-block budget hands over to FH. FH beats the segment variant except on
// filled squares, so axes beyond kDirectMaxLen use FH.

Algorithm ResolveAlgorithm(int n) {
  return n <= kDirectMaxLen ? Algorithm::kDirect : Algorithm::kFelzenszwalb;
}

Algorithm ResolveAlgorithm(const GridShape& shape) {
  // 2-D with axis 0 not periodic: the row pass uses the row-direct kernel (see RunPlan2d).
  if (shape.Rank() == 2 && (shape.periodic.empty() || !shape.periodic[0])) {
    return Algorithm::kDirect;
  }
  int longest = 1;
  for (int a = 0; a + 1 < shape.Rank(); ++a)
    longest = std::max(longest, shape.dims[static_cast<size_t>(a)]);
  return ResolveAlgorithm(longest);
}

absl::Status SquaredDistance(const GridShape& shape, std::span<const uint8_t> obstacle,
                             std::span<float> dist2, std::span<int32_t> nearest,
                             const Options& options) {
  if (auto st = CheckSizes(shape, obstacle, dist2.size(), nearest.size()); !st.ok()) return st;
  const Plan plan = MakePlan(shape, options.algorithm);
  const MapRef map{obstacle.data(), dist2.data(), nearest.empty() ? nullptr : nearest.data()};
  Dispatch(plan, std::span<const MapRef>(&map, 1), !nearest.empty(), ThreadCount(options),
           [](int64_t, int64_t) {});
  return absl::OkStatus();
}

absl::Status Distance(const GridShape& shape, std::span<const uint8_t> obstacle,
                      std::span<float> dist, std::span<int32_t> nearest, const Options& options) {
  if (auto st = CheckSizes(shape, obstacle, dist.size(), nearest.size()); !st.ok()) return st;
  const Plan plan = MakePlan(shape, options.algorithm);
  const MapRef map{obstacle.data(), dist.data(), nearest.empty() ? nullptr : nearest.data()};
  float* d = dist.data();
  Dispatch(plan, std::span<const MapRef>(&map, 1), !nearest.empty(), ThreadCount(options),
           [d](int64_t begin, int64_t count) {
             for (int64_t i = begin; i < begin + count; ++i) d[i] = std::sqrt(d[i]);
           });
  return absl::OkStatus();
}

absl::Status FuseHuman(std::span<const float> dist, std::span<const float> dist_human, float k_h,
                       std::span<float> out) {
  if (dist.size() != dist_human.size() || dist.size() != out.size()) {
    return absl::InvalidArgumentError(absl::StrCat("FuseHuman: size mismatch ", dist.size(), ", ",
                                                   dist_human.size(), ", ", out.size()));
  }
  if (!(k_h >= 1.0F) || !std::isfinite(k_h)) {
    return absl::InvalidArgumentError(absl::StrCat("FuseHuman: k_h = ", k_h, " must be >= 1"));
  }
  const float inv = 1.0F / k_h;
  for (size_t i = 0; i < out.size(); ++i) out[i] = std::min(dist[i], dist_human[i] * inv);
  return absl::OkStatus();
}

absl::Status AdaptiveDistance(const GridShape& shape, std::span<const uint8_t> obstacle,
                              std::span<const uint8_t> human, float k_h, const AdaptiveMaps& out,
                              const Options& options) {
  if (auto st = CheckSizes(shape, obstacle, out.dist.size(), out.nearest.size()); !st.ok()) {
    return st;
  }
  if (auto st = CheckSizes(shape, human, out.dist_human.size(), out.nearest_human.size());
      !st.ok()) {
    return st;
  }
  if (out.adapt.size() != out.dist.size()) {
    return absl::InvalidArgumentError("AdaptiveDistance: adapt has the wrong size");
  }
  if (out.nearest.empty() != out.nearest_human.empty()) {
    return absl::InvalidArgumentError("AdaptiveDistance: request both nearest maps or neither");
  }
  if (!(k_h >= 1.0F) || !std::isfinite(k_h)) {
    return absl::InvalidArgumentError(absl::StrCat("AdaptiveDistance: k_h = ", k_h, " < 1"));
  }
  const Plan plan = MakePlan(shape, options.algorithm);
  const bool with_nearest = !out.nearest.empty();
  const MapRef maps[2] = {
      {obstacle.data(), out.dist.data(), with_nearest ? out.nearest.data() : nullptr},
      {human.data(), out.dist_human.data(), with_nearest ? out.nearest_human.data() : nullptr}};
  float* d = out.dist.data();
  float* dh = out.dist_human.data();
  float* ad = out.adapt.data();
  const float inv = 1.0F / k_h;
  Dispatch(plan, std::span<const MapRef>(maps, 2), with_nearest, ThreadCount(options),
           [=](int64_t begin, int64_t count) {
             for (int64_t i = begin; i < begin + count; ++i) {
               const float a = std::sqrt(d[i]);
               const float b = std::sqrt(dh[i]);
               d[i] = a;
               dh[i] = b;
               ad[i] = std::min(a, b * inv);
             }
           });
  return absl::OkStatus();
}

}  // namespace ilot::edt
