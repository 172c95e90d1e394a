// `ilot-bench edt`: our exact EDT (ilot::edt) against OpenCV distanceTransform (2-D,
// DIST_MASK_PRECISE), ITK SignedMaurerDistanceMapImageFilter (N-D) and SciPy
// ndimage.distance_transform_edt (N-D, run in /usr/bin/python3 on a .npy copy of the grid; its
// own compute time, best of several repetitions). Every other impl is the median of several
// repetitions. One JSON object per line; `max_abs_diff` is the largest |theirs - ours| of the
// distances (float tolerance), so the bench also verifies the results.
//
// Ours: "ilot" = kAuto on 2 threads; "ilot-1thread"; "ilot-fh", "ilot-seg", "ilot-direct" force
// one kernel on every strided axis (on 2-D grids: on the row pass, after the column scan; kAuto
// chooses per row there) (1 thread); "ilot-separate-calls" = Distance x2 + FuseHuman.
// Timings on a machine shared with compilers are noisy: compare ms_min too.
//
// Cases: Fabbri-style 2-D images (random pixels at several densities, disks, squares, lines),
// 3-D and 4-D C-space-like grids (random blobs), and the Baxter grid 20x19x36x16 with axis 2
// periodic, alone and with the human map + fusion (THESIS-DIGEST.md §4). The other libraries do
// not wrap axes: they get the grid unrolled by (n-1)/2 cells on each side of the periodic axis,
// which is exact, and are compared on the central part.
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ilot/edt/edt.h"
#include "ilot/npy/npy.h"
#include "ilot/util/cli.h"
#include "itkImage.h"
#include "itkMultiThreaderBase.h"
#include "itkSignedMaurerDistanceMapImageFilter.h"
#include "opencv2/core.hpp"
#include "opencv2/imgproc.hpp"

namespace {

using ilot::edt::Algorithm;
using ilot::edt::GridShape;
using Clock = std::chrono::steady_clock;

constexpr int kThreads = 2;
constexpr int kMaxReps = 64;  // the machine's cores; ours and ITK run on both

struct Case {
  std::string name;
  GridShape shape;
  std::vector<uint8_t> obstacle;
  std::vector<uint8_t> human;  // non-empty: both maps + fusion
  float k_h = 1.5F;
};

struct Timing {
  double median_ms = 0.0;
  double min_ms = 0.0;
};

struct Budget {
  int max_reps;
  double ms;  // stop adding repetitions beyond this total
};

// Warm-up run, then repetitions within the budget (at least 3); median and minimum.
Timing Time(const std::function<void()>& f, const Budget& budget) {
  auto t0 = Clock::now();
  f();
  const double first = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  const int reps = std::clamp(static_cast<int>(budget.ms / std::max(first, 1e-3)), 3,
                              std::min(budget.max_reps, kMaxReps));
  std::array<double, kMaxReps> ms{};
  for (int r = 0; r < reps; ++r) {
    t0 = Clock::now();
    f();
    ms[static_cast<size_t>(r)] =
        std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }
  std::sort(ms.begin(), ms.begin() + reps);
  return {ms[static_cast<size_t>(reps / 2)], ms[0]};
}

std::string DimsJson(const std::vector<int>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) s.append(i ? "," : "").append(std::to_string(dims[i]));
  return s + "]";
}

void Emit(const Case& c, const std::string& impl, int threads, const Timing& t, double ours_ms,
          double max_abs_diff, const char* stat = "median") {
  const auto cells = static_cast<double>(c.shape.Cells());
  const double ms = std::string(stat) == "min" ? t.min_ms : t.median_ms;
  std::printf(
      "{\"case\":\"%s\",\"dims\":%s,\"cells\":%.0f,\"impl\":\"%s\",\"threads\":%d,\"ms\":%.4f,"
      "\"ms_min\":%.4f,\"stat\":\"%s\",\"ns_per_cell\":%.3f,\"ratio_vs_ours\":%.3f,"
      "\"max_abs_diff\":",
      c.name.c_str(), DimsJson(c.shape.dims).c_str(), cells, impl.c_str(), threads, ms, t.min_ms,
      stat, ms * 1e6 / cells, ms / ours_ms);
  if (std::isnan(max_abs_diff)) {
    std::printf("null}\n");
  } else {
    std::printf("%.3g}\n", max_abs_diff);
  }
  std::fflush(stdout);
}

void EmitSkip(const Case& c, const std::string& impl, const std::string& why) {
  std::printf("{\"case\":\"%s\",\"dims\":%s,\"cells\":%lld,\"impl\":\"%s\",\"skipped\":\"%s\"}\n",
              c.name.c_str(), DimsJson(c.shape.dims).c_str(),
              static_cast<long long>(c.shape.Cells()), impl.c_str(), why.c_str());
  std::fflush(stdout);
}

double MaxAbsDiff(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::isinf(a[i]) && std::isinf(b[i])) continue;
    m = std::max(m, std::abs(static_cast<double>(a[i]) - static_cast<double>(b[i])));
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Grids.

std::vector<int> Coords(const std::vector<int>& dims, int64_t flat) {
  std::vector<int> c(dims.size());
  for (int a = static_cast<int>(dims.size()) - 1; a >= 0; --a) {
    c[static_cast<size_t>(a)] = static_cast<int>(flat % dims[static_cast<size_t>(a)]);
    flat /= dims[static_cast<size_t>(a)];
  }
  return c;
}

// Balls of radius in [rmin, rmax] at random centres (wrapping on periodic axes).
std::vector<uint8_t> Blobs(const GridShape& s, int count, double rmin, double rmax,
                           std::mt19937& rng) {
  std::vector<uint8_t> g(static_cast<size_t>(s.Cells()), 0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const size_t rank = s.dims.size();
  for (int b = 0; b < count; ++b) {
    std::vector<double> centre(rank);
    for (size_t a = 0; a < rank; ++a) centre[a] = u(rng) * s.dims[a];
    const double r = rmin + u(rng) * (rmax - rmin);
    std::vector<int> lo(rank), hi(rank);
    for (size_t a = 0; a < rank; ++a) {
      lo[a] = static_cast<int>(std::floor(centre[a] - r));
      hi[a] = static_cast<int>(std::ceil(centre[a] + r));
    }
    std::vector<int> p = lo;  // odometer over the bounding box
    bool done = false;
    while (!done) {
      double d2 = 0.0;
      int64_t flat = 0;
      bool inside = true;
      for (size_t a = 0; a < rank; ++a) {
        const double d = p[a] - centre[a];
        d2 += d * d;
        int q = p[a];
        if (!s.periodic.empty() && s.periodic[a]) q = ((q % s.dims[a]) + s.dims[a]) % s.dims[a];
        if (q < 0 || q >= s.dims[a]) inside = false;
        flat = flat * s.dims[a] + q;
      }
      if (inside && d2 <= r * r) g[static_cast<size_t>(flat)] = 1;
      size_t a = rank;
      while (true) {
        if (a == 0) {
          done = true;
          break;
        }
        --a;
        if (++p[a] <= hi[a]) break;
        p[a] = lo[a];
      }
    }
  }
  return g;
}

std::vector<uint8_t> Image2d(int n, const std::string& kind, double density, std::mt19937& rng) {
  cv::Mat img(n, n, CV_8U, cv::Scalar(0));
  std::uniform_int_distribution<int> pos(0, n - 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (kind == "random") {
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) img.at<uint8_t>(y, x) = u(rng) < density ? 1 : 0;
    }
  } else if (kind == "disks") {
    for (int i = 0; i < 60; ++i) {
      cv::circle(img, {pos(rng), pos(rng)}, 4 + pos(rng) % (n / 16), cv::Scalar(1), cv::FILLED);
    }
  } else if (kind == "squares") {
    for (int i = 0; i < 60; ++i) {
      const int x = pos(rng), y = pos(rng), w = 4 + pos(rng) % (n / 12);
      cv::rectangle(img, {x, y}, {x + w, y + w}, cv::Scalar(1), cv::FILLED);
    }
  } else {  // lines: thin edges, the thesis's hard case for segments
    for (int i = 0; i < 80; ++i) {
      cv::line(img, {pos(rng), pos(rng)}, {pos(rng), pos(rng)}, cv::Scalar(1), 1);
    }
  }
  return std::vector<uint8_t>(img.datastart, img.dataend);
}

// The grid unrolled by (n-1)/2 cells on each side of every periodic axis (exact for the centre).
GridShape Unrolled(const GridShape& s, std::vector<int>* pad) {
  GridShape u{s.dims, {}, s.weights};
  pad->assign(s.dims.size(), 0);
  for (size_t a = 0; a < s.dims.size(); ++a) {
    if (!s.periodic.empty() && s.periodic[a]) {
      (*pad)[a] = (s.dims[a] - 1) / 2;
      u.dims[a] += 2 * (*pad)[a];
    }
  }
  return u;
}

template <class T>
std::vector<T> Unroll(const GridShape& s, const GridShape& u, const std::vector<int>& pad,
                      const std::vector<T>& g) {
  std::vector<T> out(static_cast<size_t>(u.Cells()));
  for (int64_t i = 0; i < u.Cells(); ++i) {
    auto c = Coords(u.dims, i);
    int64_t flat = 0;
    for (size_t a = 0; a < c.size(); ++a) {
      const int q = ((c[a] - pad[a]) % s.dims[a] + s.dims[a]) % s.dims[a];
      flat = flat * s.dims[a] + q;
    }
    out[static_cast<size_t>(i)] = g[static_cast<size_t>(flat)];
  }
  return out;
}

std::vector<float> Crop(const GridShape& s, const GridShape& u, const std::vector<int>& pad,
                        const std::vector<float>& g) {
  std::vector<float> out(static_cast<size_t>(s.Cells()));
  for (int64_t i = 0; i < s.Cells(); ++i) {
    auto c = Coords(s.dims, i);
    int64_t flat = 0;
    for (size_t a = 0; a < c.size(); ++a) flat = flat * u.dims[a] + c[a] + pad[a];
    out[static_cast<size_t>(i)] = g[static_cast<size_t>(flat)];
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// ITK.

template <unsigned D>
std::vector<float> ItkMaurer(const GridShape& s, const std::vector<uint8_t>& g,
                             const Budget& budget, Timing* t) {
  using In = itk::Image<uint8_t, D>;
  using Out = itk::Image<float, D>;
  typename In::Pointer img = In::New();
  typename In::SizeType size;
  typename In::SpacingType spacing;
  for (unsigned a = 0; a < D; ++a) {  // ITK index 0 is the fastest axis (our last)
    size[a] = static_cast<itk::SizeValueType>(s.dims[D - 1 - a]);
    spacing[a] = s.weights.empty() ? 1.0 : static_cast<double>(s.weights[D - 1 - a]);
  }
  img->SetRegions(typename In::RegionType(size));
  img->SetSpacing(spacing);
  img->Allocate();
  std::memcpy(img->GetBufferPointer(), g.data(), g.size());
  using Filter = itk::SignedMaurerDistanceMapImageFilter<In, Out>;
  typename Filter::Pointer f = Filter::New();
  f->SetInput(img);
  f->SetSquaredDistance(false);
  f->SetUseImageSpacing(true);
  f->SetInsideIsPositive(false);
  f->SetBackgroundValue(0);
  f->SetNumberOfWorkUnits(kThreads);
  *t = Time(
      [&] {
        f->Modified();
        f->Update();
      },
      budget);
  const float* p = f->GetOutput()->GetBufferPointer();
  std::vector<float> out(p, p + g.size());
  for (float& v : out) v = std::max(v, 0.0F);  // inside is negative; ours is 0 on obstacles
  return out;
}

std::vector<float> Itk(const GridShape& s, const std::vector<uint8_t>& g, const Budget& budget,
                       Timing* t) {
  switch (s.Rank()) {
    case 2:
      return ItkMaurer<2>(s, g, budget, t);
    case 3:
      return ItkMaurer<3>(s, g, budget, t);
    case 4:
      return ItkMaurer<4>(s, g, budget, t);
    default:
      return {};
  }
}

// ---------------------------------------------------------------------------------------------
// SciPy: one python process per case, timing itself; returns false if unavailable.

constexpr const char* kScipyScript =
    "import sys, time, numpy as np\n"
    "from scipy import ndimage\n"
    "reps = int(sys.argv[1]); w = [float(x) for x in sys.argv[2].split(\",\")]\n"
    "ins = sys.argv[3::2]; outs = sys.argv[4::2]\n"
    "free = [np.load(p) == 0 for p in ins]\n"
    "ts = []\n"
    "for r in range(reps):\n"
    "    t = time.perf_counter()\n"
    "    res = [ndimage.distance_transform_edt(f, sampling=w) for f in free]\n"
    "    ts.append(time.perf_counter() - t)\n"
    "for o, d in zip(outs, res): np.save(o, d.astype(np.float32))\n"
    "print(min(ts) * 1e3, float(np.median(ts)) * 1e3)\n";

bool HaveScipy() {
  static const bool have =
      std::system("/usr/bin/python3 -c 'import numpy, scipy.ndimage' >/dev/null 2>&1") == 0;
  return have;
}

bool Scipy(const std::string& dir, const GridShape& s,
           const std::vector<std::vector<uint8_t>>& grids, int reps, Timing* t,
           std::vector<std::vector<float>>* out) {
  std::string w;
  for (int a = 0; a < s.Rank(); ++a) {
    w.append(a ? "," : "")
        .append(std::to_string(s.weights.empty() ? 1.0F : s.weights[static_cast<size_t>(a)]));
  }
  std::vector<int64_t> shape(s.dims.begin(), s.dims.end());
  std::string cmd =
      "/usr/bin/python3 -c '" + std::string(kScipyScript) + "' " + std::to_string(reps) + " " + w;
  for (size_t i = 0; i < grids.size(); ++i) {
    const std::string in = dir + "/in" + std::to_string(i) + ".npy";
    const std::string o = dir + "/out" + std::to_string(i) + ".npy";
    if (!ilot::npy::WriteNpy(in, "uint8", shape, grids[i].data()).ok()) return false;
    cmd.append(" ").append(in).append(" ").append(o);
  }
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return false;
  double best = 0.0, median = 0.0;
  const int got = std::fscanf(p, "%lf %lf", &best, &median);
  if (::pclose(p) != 0 || got != 2) return false;
  *t = {median, best};
  out->clear();
  for (size_t i = 0; i < grids.size(); ++i) {
    auto a = ilot::npy::ReadNpy(dir + "/out" + std::to_string(i) + ".npy");
    if (!a.ok() || a->dtype != "float32") return false;
    std::vector<float> v(a->data.size() / 4);
    std::memcpy(v.data(), a->data.data(), a->data.size());
    out->push_back(std::move(v));
  }
  return true;
}

// ---------------------------------------------------------------------------------------------

struct OursResult {
  std::vector<float> dist, dist_human, adapt;
};

// Runs ours with the given algorithm/threads; returns the outputs of the last repetition.
OursResult RunOurs(const Case& c, Algorithm alg, int threads, const Budget& budget, Timing* t) {
  const auto cells = static_cast<size_t>(c.shape.Cells());
  OursResult r;
  r.dist.resize(cells);
  const ilot::edt::Options opt{alg, threads};
  if (c.human.empty()) {
    *t = Time([&] { (void)ilot::edt::Distance(c.shape, c.obstacle, r.dist, {}, opt); }, budget);
  } else {
    r.dist_human.resize(cells);
    r.adapt.resize(cells);
    const ilot::edt::AdaptiveMaps maps{r.dist, r.dist_human, r.adapt, {}, {}};
    *t = Time(
        [&] { (void)ilot::edt::AdaptiveDistance(c.shape, c.obstacle, c.human, c.k_h, maps, opt); },
        budget);
  }
  return r;
}

double DiffAll(const Case& c, const OursResult& ours,
               const std::vector<std::vector<float>>& theirs) {
  if (theirs.empty()) return std::numeric_limits<double>::quiet_NaN();
  double m = MaxAbsDiff(ours.dist, theirs[0]);
  if (!c.human.empty()) {
    if (theirs.size() < 2) return std::numeric_limits<double>::infinity();
    m = std::max(m, MaxAbsDiff(ours.dist_human, theirs[1]));
    std::vector<float> fused(ours.dist.size());
    (void)ilot::edt::FuseHuman(theirs[0], theirs[1], c.k_h, fused);
    m = std::max(m, MaxAbsDiff(ours.adapt, fused));
  }
  return m;
}

void RunCase(const Case& c, bool quick, const std::string& tmp) {
  const Budget ours_budget{quick ? 15 : 41, quick ? 150.0 : 800.0};
  const Budget other_budget{quick ? 3 : 9, quick ? 300.0 : 1500.0};
  Timing t_ours;
  const OursResult ours = RunOurs(c, Algorithm::kAuto, kThreads, ours_budget, &t_ours);
  const double base = t_ours.median_ms;
  Emit(c, "ilot", kThreads, t_ours, base, 0.0);
  struct Variant {
    const char* name;
    Algorithm alg;
    int threads;
  };
  for (const Variant v : {Variant{"ilot-1thread", Algorithm::kAuto, 1},
                          Variant{"ilot-fh", Algorithm::kFelzenszwalb, 1},
                          Variant{"ilot-seg", Algorithm::kSegments, 1},
                          Variant{"ilot-direct", Algorithm::kDirect, 1}}) {
    Timing t;
    const OursResult r = RunOurs(c, v.alg, v.threads, ours_budget, &t);
    Emit(c, v.name, v.threads, t, base, DiffAll(c, ours, {r.dist, r.dist_human}));
  }
  if (!c.human.empty()) {
    // The same work as three separate calls (no shared passes).
    Timing t;
    OursResult r{std::vector<float>(ours.dist.size()), std::vector<float>(ours.dist.size()),
                 std::vector<float>(ours.dist.size())};
    const ilot::edt::Options opt{Algorithm::kAuto, kThreads};
    t = Time(
        [&] {
          (void)ilot::edt::Distance(c.shape, c.obstacle, r.dist, {}, opt);
          (void)ilot::edt::Distance(c.shape, c.human, r.dist_human, {}, opt);
          (void)ilot::edt::FuseHuman(r.dist, r.dist_human, c.k_h, r.adapt);
        },
        ours_budget);
    Emit(c, "ilot-separate-calls", kThreads, t, base, DiffAll(c, ours, {r.dist, r.dist_human}));
  }

  // The others see the grid unrolled on periodic axes.
  std::vector<int> pad;
  const GridShape u = Unrolled(c.shape, &pad);
  const bool wraps = u.dims != c.shape.dims;
  std::vector<std::vector<uint8_t>> grids = {wraps ? Unroll(c.shape, u, pad, c.obstacle)
                                                   : c.obstacle};
  if (!c.human.empty()) grids.push_back(wraps ? Unroll(c.shape, u, pad, c.human) : c.human);
  auto crop = [&](std::vector<float> v) { return wraps ? Crop(c.shape, u, pad, v) : v; };

  if (c.shape.Rank() == 2 && c.shape.weights.empty()) {
    std::vector<cv::Mat> src;
    for (const auto& g : grids) {
      cv::Mat m(u.dims[0], u.dims[1], CV_8U);
      for (size_t i = 0; i < g.size(); ++i) m.data[i] = g[i] != 0 ? 0 : 255;
      src.push_back(m);
    }
    std::vector<cv::Mat> dst(src.size());
    const Timing t = Time(
        [&] {
          for (size_t i = 0; i < src.size(); ++i) {
            cv::distanceTransform(src[i], dst[i], cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
          }
        },
        other_budget);
    std::vector<std::vector<float>> theirs;
    for (const auto& d : dst)
      theirs.push_back(crop(std::vector<float>(d.begin<float>(), d.end<float>())));
    Emit(c, "opencv", cv::getNumThreads(), t, base, DiffAll(c, ours, theirs));
  } else {
    EmitSkip(c, "opencv", "2-D only");
  }

  if (u.Rank() >= 2 && u.Rank() <= 4) {
    std::vector<std::vector<float>> theirs;
    Timing total{0.0, 0.0};
    for (const auto& g : grids) {
      Timing t;
      theirs.push_back(crop(Itk(u, g, other_budget, &t)));
      total.median_ms += t.median_ms;
      total.min_ms += t.min_ms;
    }
    Emit(c, "itk-maurer", kThreads, total, base, DiffAll(c, ours, theirs));
  }

  if (HaveScipy()) {
    Timing t;
    std::vector<std::vector<float>> theirs;
    if (Scipy(tmp, u, grids, other_budget.max_reps, &t, &theirs)) {
      for (auto& v : theirs) v = crop(v);
      Emit(c, "scipy", 1, t, base, DiffAll(c, ours, theirs), "min");
    } else {
      EmitSkip(c, "scipy", "python run failed");
    }
  } else {
    EmitSkip(c, "scipy", "/usr/bin/python3 with numpy+scipy not found");
  }
}

std::vector<Case> MakeCases(bool quick) {
  std::vector<Case> cases;
  std::mt19937 rng(20240611);
  const int n2 = quick ? 512 : 1024;
  for (const double density : {0.01, 0.1, 0.5}) {
    const int pct = static_cast<int>(density * 100);
    cases.push_back({"2d-random-" + std::to_string(pct) + "pct",
                     GridShape{.dims = {n2, n2}},
                     Image2d(n2, "random", density, rng),
                     {}});
  }
  for (const char* kind : {"disks", "squares", "lines"}) {
    cases.push_back(
        {std::string("2d-") + kind, GridShape{.dims = {n2, n2}}, Image2d(n2, kind, 0.0, rng), {}});
  }
  {
    const int n = quick ? 48 : 96;
    GridShape s{.dims = {n, n, n}};
    cases.push_back({"3d-blobs", s, Blobs(s, 40, n / 16.0, n / 6.0, rng), {}});
  }
  {
    const int n = quick ? 16 : 28;
    GridShape s{.dims = {n, n, n, n}};
    cases.push_back({"4d-blobs", s, Blobs(s, 30, n / 10.0, n / 4.0, rng), {}});
  }
  GridShape baxter{.dims = {20, 19, 36, 16}, .periodic = {false, false, true, false}};
  const auto obstacle = Blobs(baxter, 25, 2.0, 5.0, rng);
  cases.push_back({"baxter-4d", baxter, obstacle, {}});
  cases.push_back({"baxter-4d-both+fusion", baxter, obstacle, Blobs(baxter, 3, 2.0, 4.0, rng)});
  return cases;
}

int RunEdtBench(const ilot::cli::Args& args) {
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const std::string only = ilot::cli::FlagOr(args, "--case", "");
  itk::MultiThreaderBase::SetGlobalDefaultNumberOfThreads(kThreads);
  char tmpl[] = "/tmp/ilot-edt-bench-XXXXXX";
  const char* dir = ::mkdtemp(tmpl);
  if (dir == nullptr) {
    std::fprintf(stderr, "edt bench: cannot create a temp dir\n");
    return 1;
  }
  for (const Case& c : MakeCases(quick)) {
    if (!only.empty() && c.name.find(only) == std::string::npos) continue;
    RunCase(c, quick, dir);
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}

const ilot::cli::Registrar kReg{"edt", "distance transforms vs OpenCV/ITK/SciPy", &RunEdtBench};

}  // namespace
