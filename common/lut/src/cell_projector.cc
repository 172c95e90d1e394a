#include "ilot/lut/cell_projector.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ilot::lut {
namespace {

using robot::Shape;
using robot::ShapeType;
constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr double kEps = 1e-9;  // geometric slack, always on the conservative side

double WrapTwoPi(double a) {
  a = std::fmod(a, kTwoPi);
  return a < 0 ? a + kTwoPi : a;
}

// A set of body-frame angles (radians), as closed arcs [lo, hi] with hi - lo <= 2 pi.
struct Arcs {
  // Left uninitialised on purpose: only the first n entries are ever read (hot path).
  struct Bounds {
    double first, second;
  };
  Bounds arc[32];
  int n = 0;
  bool all = false;
  void Add(double lo, double hi) {
    if (n < 32) {
      arc[n++] = {lo, hi};
    } else {
      all = true;  // never drop an arc: over capacity, be conservative
    }
  }
};

// A set of body-frame angles {psi : cos(psi - centre) >= c}: none, all, or one arc.
enum class ArcKind { kNone, kAll, kArc };

// Point rho*(cos psi, sin psi) within w of the 2-D point at polar (rc, centre) (Al-Kashi).
ArcKind DiscCos(double rho, double rc, double w, double& c) {
  if (w < 0) return ArcKind::kNone;
  if (rho < kEps || rc < kEps) {
    // The distance does not depend on the angle.
    return std::abs(rho - rc) <= w + kEps ? ArcKind::kAll : ArcKind::kNone;
  }
  c = (rho * rho + rc * rc - w * w) / (2 * rho * rc);
  if (c <= -1) return ArcKind::kAll;
  return c > 1 + kEps ? ArcKind::kNone : ArcKind::kArc;
}

// Point rho*(cos psi, sin psi) within w of the segment [a, b] (0 <= a <= b) on the ray at angle
// `centre`: the thesis's rectangle formula, corrected. The distance to such a segment grows
// monotonically with the angle to the ray, so the set is one arc whose half-width solves
// distance = w in the band, far-end or near-end regime.
ArcKind RadialCos(double rho, double a, double b, double w, double& c) {
  if (w < 0) return ArcKind::kNone;
  if (rho + a <= w) return ArcKind::kAll;
  const double f0 = rho < a ? a - rho : (rho > b ? rho - b : 0.0);
  if (f0 > w + kEps) return ArcKind::kNone;
  const double band = rho > w ? std::sqrt(rho * rho - w * w) : -1.0;  // rho cos(half-width)
  if (band >= a && band <= b) {
    c = band / rho;
  } else if (band > b) {
    c = (rho * rho + b * b - w * w) / (2 * rho * b);
  } else if (a > 0) {
    c = (rho * rho + a * a - w * w) / (2 * rho * a);
  } else {
    return ArcKind::kAll;
  }
  return c <= -1 ? ArcKind::kAll : ArcKind::kArc;
}

void AddCosArc(ArcKind kind, double c, double centre, Arcs& out) {
  if (kind == ArcKind::kAll) out.all = true;
  if (kind != ArcKind::kArc) return;
  const double h = std::acos(std::min(1.0, c)) + kEps;
  out.Add(centre - h, centre + h);
}

void DiscArcs(double rho, const Eigen::Vector2d& ctr, double w, Arcs& out) {
  double c = 0;
  const ArcKind k = DiscCos(rho, ctr.norm(), w, c);
  AddCosArc(k, c, std::atan2(ctr.y(), ctr.x()), out);
}

// Angles at which rho*(cos psi, sin psi) lies in the rectangle {|(x - c).u| <= hu, |(x - c).v| <=
// hv} (v = u rotated by +90 degrees): the circle is cut by the four side lines, arcs between cuts
// are classified by their mid-point (thesis Algorithm 3).
void RectArcs(double rho, const Eigen::Vector2d& c, const Eigen::Vector2d& u, double hu, double hv,
              Arcs& out) {
  if (hu < 0 || hv < 0) return;
  const Eigen::Vector2d v(-u.y(), u.x());
  const double cu = c.dot(u), cv = c.dot(v);
  auto inside = [&](double psi) {
    const Eigen::Vector2d p(rho * std::cos(psi), rho * std::sin(psi));
    return std::abs(p.dot(u) - cu) <= hu + kEps && std::abs(p.dot(v) - cv) <= hv + kEps;
  };
  if (rho < kEps) {
    if (inside(0)) out.all = true;
    return;
  }
  std::array<double, 8> cut{};
  int nc = 0;
  const double au = std::atan2(u.y(), u.x()), av = std::atan2(v.y(), v.x());
  for (const auto& [a, vals] :
       {std::pair{au, std::array{cu - hu, cu + hu}}, std::pair{av, std::array{cv - hv, cv + hv}}}) {
    for (double val : vals) {
      const double x = val / rho;
      if (x < -1 || x > 1) continue;
      const double h = std::acos(x);
      cut[static_cast<size_t>(nc++)] = WrapTwoPi(a + h);
      cut[static_cast<size_t>(nc++)] = WrapTwoPi(a - h);
    }
  }
  if (nc == 0) {
    if (inside(0)) out.all = true;
    return;
  }
  for (int i = 1; i < nc; ++i) {  // insertion sort of at most 8 angles
    const double key = cut[static_cast<size_t>(i)];
    int j = i - 1;
    for (; j >= 0 && cut[static_cast<size_t>(j)] > key; --j)
      cut[static_cast<size_t>(j) + 1] = cut[static_cast<size_t>(j)];
    cut[static_cast<size_t>(j + 1)] = key;
  }
  bool any_out = false;
  for (int i = 0; i < nc; ++i) {
    const double lo = cut[static_cast<size_t>(i)];
    const double hi = i + 1 < nc ? cut[static_cast<size_t>(i + 1)] : cut[0] + kTwoPi;
    if (hi - lo < 1e-15) continue;
    if (inside(0.5 * (lo + hi))) {
      out.Add(lo - kEps, hi + kEps);
    } else {
      any_out = true;
    }
  }
  if (!any_out) out.all = true;
}

double IntervalDistance(double z, double lo, double hi) {
  return z < lo ? lo - z : (z > hi ? z - hi : 0.0);
}

}  // namespace

void AxisMask::SetRange(int lo, int hi) {
  for (int i = lo; i <= hi;) {
    const int word = i >> 6, bit = i & 63;
    const int span = std::min(hi - i + 1, 64 - bit);
    const uint64_t bits = span == 64 ? ~uint64_t{0} : ((uint64_t{1} << span) - 1) << bit;
    w[static_cast<size_t>(word)] |= bits;
    i += span;
  }
}

CellProjector::CellProjector(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                             BodySelection bodies)
    : grid_(grid) {
  const auto shapes = robot.PlanningShapes(bodies.robot, bodies.parts);
  const int n = robot.planning_dofs();
  static_shapes_ = shapes[0];
  levels_.resize(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const robot::Joint& j = robot.joints()[static_cast<size_t>(k)];
    Level& lv = levels_[static_cast<size_t>(k)];
    lv.type = j.type;
    lv.offset = j.type == robot::JointType::kRevolute ? j.theta : 0.0;
    lv.axis = robot.axes()[static_cast<size_t>(k)];
    const Eigen::Isometry3d F = j.FixedPart();
    for (const Shape& s : shapes[static_cast<size_t>(k) + 1]) {
      LevelShape ls{s.Transformed(F), Method::kSampled};
      const Shape& t = ls.shape;
      const bool capsule_like = t.type == ShapeType::kCapsule || t.type == ShapeType::kCylinder;
      const bool vertical = capsule_like && (t.a.head<2>() - t.b.head<2>()).norm() < 1e-12;
      const bool horizontal = capsule_like && std::abs(t.a.z() - t.b.z()) < 1e-12;
      int upright_col = -1;
      for (int c = 0; c < 3 && t.type == ShapeType::kBox; ++c) {
        if (std::abs(t.rotation(2, c)) > 1 - 1e-12) upright_col = c;
      }
      if (j.type == robot::JointType::kRevolute) {
        if (t.type == ShapeType::kSphere)
          ls.method = Method::kDisc;
        else if (vertical)
          ls.method =
              t.type == ShapeType::kCapsule ? Method::kVerticalCapsule : Method::kVerticalCylinder;
        else if (horizontal) {
          // Cylinders are solved as their enclosing capsule (conservative).
          const Eigen::Vector2d a2 = t.a.head<2>(), b2 = t.b.head<2>();
          const double cross = a2.x() * b2.y() - a2.y() * b2.x();
          const bool radial = std::abs(cross) < 1e-12 && a2.dot(b2) >= -1e-12;
          ls.method = radial ? Method::kRadialCapsule : Method::kHorizontalCapsule;
        } else if (upright_col >= 0) {
          ls.method = Method::kUprightBox;
        }
      } else {
        if (t.type == ShapeType::kSphere)
          ls.method = Method::kLineSphere;
        else if (vertical)
          ls.method = Method::kLineVertical;
      }
      ls.rho_a = t.a.head<2>().norm();
      ls.phi_a = std::atan2(t.a.y(), t.a.x());
      ls.rho_b = t.b.head<2>().norm();
      ls.phi_b = std::atan2(t.b.y(), t.b.x());
      ls.zlo = std::min(t.a.z(), t.b.z());
      ls.zhi = std::max(t.a.z(), t.b.z());
      if (ls.method == Method::kRadialCapsule && ls.rho_a > ls.rho_b) {
        std::swap(ls.rho_a, ls.rho_b);
        std::swap(ls.phi_a, ls.phi_b);
      }
      if (ls.method == Method::kRadialCapsule && ls.rho_b > 0 && ls.rho_a < 1e-12) {
        ls.phi_a = ls.phi_b;  // the ray's direction is the far end's
      }
      ls.cos_a = std::cos(ls.phi_a);
      ls.sin_a = std::sin(ls.phi_a);
      lv.shapes.push_back(ls);
    }
    for (int i = 0; i < lv.axis.cells; ++i) {
      const double q = lv.axis.Center(i);
      lv.centers.push_back(q);
      lv.cos_psi.push_back(std::cos(q + lv.offset));
      lv.sin_psi.push_back(std::sin(q + lv.offset));
      const Eigen::Isometry3d T = j.Transform(q);
      lv.inv_rot.push_back(T.linear().transpose());
      lv.inv_trans.push_back(T.translation());
    }
  }
  // Strides and reach bounds, deepest first. rho = radius of a ball about frame f's origin that
  // holds every shape of frames >= f for every configuration.
  uint32_t stride = 1;
  double rho_next = -1;  // for frame k+1
  for (int k = n - 1; k >= 0; --k) {
    Level& lv = levels_[static_cast<size_t>(k)];
    lv.stride = stride;
    stride *= static_cast<uint32_t>(lv.axis.cells);
    const robot::Joint& j = robot.joints()[static_cast<size_t>(k)];
    // rho of frame k+1: its own shapes and what hangs below.
    double rho = rho_next;
    for (const Shape& s : shapes[static_cast<size_t>(k) + 1]) {
      rho = std::max(rho, s.BoundingRadiusAboutOrigin());
    }
    if (rho >= 0) {
      if (j.type == robot::JointType::kRevolute) {
        lv.bound_z = j.d;
        lv.bound_r = std::abs(j.r) + rho;
      } else {
        lv.bound_z = j.d + 0.5 * (j.min + j.max);
        lv.bound_r = std::hypot(j.r, 0.5 * (j.max - j.min)) + rho;
      }
      lv.bound_r += kEps;
    }
    // rho of frame k: add the offset of frame k+1's origin.
    if (rho >= 0) {
      const double t =
          j.type == robot::JointType::kRevolute
              ? std::hypot(j.d, j.r)
              : std::hypot(j.r, std::max(std::abs(j.d + j.min), std::abs(j.d + j.max)));
      rho_next = t + rho;
    } else {
      rho_next = -1;
    }
  }
  ccells_ = stride;
  for (int k = 0; k + 1 < n; ++k) {
    Level& lv = levels_[static_cast<size_t>(k)];
    const Eigen::Isometry3d F = robot.joints()[static_cast<size_t>(k)].FixedPart();
    lv.reach_o = F * Eigen::Vector3d(0, 0, levels_[static_cast<size_t>(k) + 1].bound_z);
    lv.reach_rho = lv.reach_o.head<2>().norm();
    const double ph = std::atan2(lv.reach_o.y(), lv.reach_o.x());
    lv.reach_cos = std::cos(ph);
    lv.reach_sin = std::sin(ph);
  }
}

std::vector<CellProjector::Method> CellProjector::Methods(int level) const {
  std::vector<Method> m;
  for (const auto& s : levels_[static_cast<size_t>(level)].shapes) m.push_back(s.method);
  return m;
}

void CellProjector::AngleIntervalToMask(const Level& lv, double q_lo, double q_hi,
                                        AxisMask& m) const {
  const auto& ax = lv.axis;
  const int n = ax.cells;
  if (q_hi - q_lo >= kTwoPi - 1e-12) {
    m.SetRange(0, n - 1);
    return;
  }
  // Shift the interval by whole turns so that it starts in [min, min + 2 pi); then try it one
  // turn earlier, as is, and later while it can still meet a centre.
  const double turns = std::floor((q_lo - ax.min) / kTwoPi);
  const double lo = q_lo - turns * kTwoPi, hi = q_hi - turns * kTwoPi;
  const double c_first = lv.centers.front(), c_last = lv.centers.back();
  const double inv_step = 1.0 / ax.step;
  for (double off = -kTwoPi; lo + off <= c_last; off += kTwoPi) {
    const double a = lo + off, b = hi + off;
    if (b < c_first) continue;
    // Unclamped centres: cells 0..n-2 (cell n-1 may be clamped to the joint limit).
    const int i_lo = std::max(0, static_cast<int>(std::ceil((a - ax.min) * inv_step - 0.5)));
    const int i_hi = std::min(n - 2, static_cast<int>(std::floor((b - ax.min) * inv_step - 0.5)));
    if (i_lo <= i_hi) m.SetRange(i_lo, i_hi);
    if (c_last >= a && c_last <= b) m.Set(n - 1);
  }
}

void CellProjector::ValueIntervalToMask(const Level& lv, double lo, double hi, AxisMask& m) const {
  const auto& ax = lv.axis;
  const int n = ax.cells;
  lo -= kEps;
  hi += kEps;
  const int i_lo = std::max(0, static_cast<int>(std::ceil((lo - ax.min) / ax.step - 0.5)));
  const int i_hi = std::min(n - 2, static_cast<int>(std::floor((hi - ax.min) / ax.step - 0.5)));
  if (i_lo <= i_hi) m.SetRange(i_lo, i_hi);
  const double c_last = lv.centers.back();
  if (c_last >= lo && c_last <= hi) m.Set(n - 1);
}

AxisMask CellProjector::SolveLevelBySampling(int level, const Eigen::Vector3d& p,
                                             double radius) const {
  const Level& lv = levels_[static_cast<size_t>(level)];
  AxisMask m;
  for (int i = 0; i < lv.axis.cells; ++i) {
    Eigen::Vector3d pb;
    if (lv.type == robot::JointType::kRevolute) {
      const double psi = lv.centers[static_cast<size_t>(i)] + lv.offset;
      pb = Eigen::AngleAxisd(-psi, Eigen::Vector3d::UnitZ()) * p;
    } else {
      pb = p - Eigen::Vector3d(0, 0, lv.centers[static_cast<size_t>(i)]);
    }
    for (const LevelShape& s : lv.shapes) {
      if (robot::DistanceToPoint(s.shape, pb) <= radius) {
        m.Set(i);
        break;
      }
    }
  }
  return m;
}

namespace {

// Bits i (i < end) with cp[i] * cb + sp[i] * sb >= thr. Same operations and rounding in both
// versions (no FMA), so the LUT's bytes do not depend on the CPU.
uint64_t CosBitsScalar(const double* cp, const double* sp, int end, double cb, double sb,
                       double thr) {
  uint64_t bits = 0;
  for (int i = 0; i < end; ++i) bits |= static_cast<uint64_t>(cp[i] * cb + sp[i] * sb >= thr) << i;
  return bits;
}

__attribute__((target("avx2"))) uint64_t CosBitsAvx2(const double* cp, const double* sp, int end,
                                                     double cb, double sb, double thr) {
  const __m256d vcb = _mm256_set1_pd(cb), vsb = _mm256_set1_pd(sb), vthr = _mm256_set1_pd(thr);
  uint64_t bits = 0;
  int i = 0;
  for (; i + 4 <= end; i += 4) {
    const __m256d x = _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(cp + i), vcb),
                                    _mm256_mul_pd(_mm256_loadu_pd(sp + i), vsb));
    bits |= static_cast<uint64_t>(_mm256_movemask_pd(_mm256_cmp_pd(x, vthr, _CMP_GE_OQ))) << i;
  }
  for (; i < end; ++i) bits |= static_cast<uint64_t>(cp[i] * cb + sp[i] * sb >= thr) << i;
  return bits;
}

const bool kHasAvx2 = __builtin_cpu_supports("avx2");

}  // namespace

void CellProjector::CosMask(const Level& lv, double cb, double sb, double c, AxisMask& m) {
  // Cells whose joint angle psi has cos(psi - beta) >= c, with (cos beta, sin beta) = (cb, sb).
  const double thr = c - 1e-13;
  const int n = lv.axis.cells;
  const double* cp = lv.cos_psi.data();
  const double* sp = lv.sin_psi.data();
  for (int w = 0; w * 64 < n; ++w) {
    const int end = std::min(64, n - w * 64);
    m.w[static_cast<size_t>(w)] |= kHasAvx2
                                       ? CosBitsAvx2(cp + w * 64, sp + w * 64, end, cb, sb, thr)
                                       : CosBitsScalar(cp + w * 64, sp + w * 64, end, cb, sb, thr);
  }
}

AxisMask CellProjector::ReachMask(int level, const Eigen::Vector3d& p, double radius) const {
  // Children i of this level whose sub-tree ball (level + 1's bound, centred at `reach_o` before
  // the joint motion) comes within reach of the point.
  const Level& lv = levels_[static_cast<size_t>(level)];
  const Level& next = levels_[static_cast<size_t>(level) + 1];
  AxisMask m;
  if (next.bound_r < 0) return m;
  const double r = next.bound_r + radius;
  const Eigen::Vector3d& o = lv.reach_o;
  if (lv.type == robot::JointType::kPrismatic) {
    const double dxy2 = (p.x() - o.x()) * (p.x() - o.x()) + (p.y() - o.y()) * (p.y() - o.y());
    if (dxy2 > r * r) return m;
    const double h = std::sqrt(r * r - dxy2);
    ValueIntervalToMask(lv, p.z() - o.z() - h, p.z() - o.z() + h, m);
    return m;
  }
  const double rho2 = p.x() * p.x() + p.y() * p.y(), dz = p.z() - o.z();
  const double rho = std::sqrt(rho2);
  const double num = rho2 + lv.reach_rho * lv.reach_rho + dz * dz - r * r;
  const double den = 2 * rho * lv.reach_rho;
  if (den < kEps) {
    if (num <= den) m.SetRange(0, lv.axis.cells - 1);
    return m;
  }
  const double c = num / den;
  if (c <= -1) {
    m.SetRange(0, lv.axis.cells - 1);
    return m;
  }
  if (c > 1) return m;
  const double cphi = p.x() / rho, sphi = p.y() / rho;
  // cos(phi - psi - phi_o) >= c  <=>  cos(psi - (phi - phi_o)) >= c
  CosMask(lv, cphi * lv.reach_cos + sphi * lv.reach_sin, sphi * lv.reach_cos - cphi * lv.reach_sin,
          c, m);
  return m;
}

AxisMask CellProjector::SolveLevel(int level, const Eigen::Vector3d& p, double radius) const {
  const Level& lv = levels_[static_cast<size_t>(level)];
  AxisMask m;
  const double R = radius + kEps;
  if (lv.type == robot::JointType::kPrismatic) {
    const double px = p.x(), py = p.y(), pz = p.z();
    for (const LevelShape& ls : lv.shapes) {
      const Shape& s = ls.shape;
      if (ls.method == Method::kLineSphere) {
        const double rs = s.radius + R;
        const double d2 = (px - s.a.x()) * (px - s.a.x()) + (py - s.a.y()) * (py - s.a.y());
        if (d2 > rs * rs) continue;
        const double h = std::sqrt(rs * rs - d2);
        ValueIntervalToMask(lv, pz - s.a.z() - h, pz - s.a.z() + h, m);
      } else if (ls.method == Method::kLineVertical) {
        const double dxy =
            std::sqrt((px - s.a.x()) * (px - s.a.x()) + (py - s.a.y()) * (py - s.a.y()));
        const double zlo = std::min(s.a.z(), s.b.z()), zhi = std::max(s.a.z(), s.b.z());
        double h = 0;
        if (s.type == ShapeType::kCapsule) {
          if (dxy > s.radius + R) continue;
          h = std::sqrt((s.radius + R) * (s.radius + R) - dxy * dxy);
        } else {
          if (dxy > s.radius + R) continue;
          const double e = std::max(0.0, dxy - s.radius);
          h = std::sqrt(std::max(0.0, R * R - e * e));
        }
        ValueIntervalToMask(lv, pz - zhi - h, pz - zlo + h, m);
      } else {
        AxisMask one;
        for (int i = 0; i < lv.axis.cells; ++i) {
          const Eigen::Vector3d pb = p - Eigen::Vector3d(0, 0, lv.centers[static_cast<size_t>(i)]);
          if (robot::DistanceToPoint(s, pb) <= radius) one.Set(i);
        }
        m |= one;
      }
    }
    return m;
  }

  // Revolute: body-frame angles psi' where the point lies in the inflated shape; the joint then
  // satisfies theta + q = psi = phi - psi'. Discs and radial capsules give one arc
  // {cos(psi' - centre) >= c}, i.e. cos(psi - (phi - centre)) >= c, tested on every cell centre
  // with two products (no trigonometry); other shapes go through explicit angle arcs.
  const double rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
  const double cphi = rho > 0 ? p.x() / rho : 1.0, sphi = rho > 0 ? p.y() / rho : 0.0;
  const int n = lv.axis.cells;
  auto cos_mask = [&](ArcKind kind, double c, const LevelShape& ls) {
    if (kind == ArcKind::kAll) {
      m.SetRange(0, n - 1);
      return true;
    }
    if (kind != ArcKind::kArc) return false;
    const double cb = cphi * ls.cos_a + sphi * ls.sin_a;  // cos(phi - centre)
    const double sb = sphi * ls.cos_a - cphi * ls.sin_a;  // sin(phi - centre)
    CosMask(lv, cb, sb, c, m);
    return false;
  };
  double phi = 0;
  bool have_phi = false;
  Arcs arcs;
  for (const LevelShape& ls : lv.shapes) {
    const Shape& s = ls.shape;
    double c = 0;  // cos threshold of an arc
    switch (ls.method) {
      case Method::kDisc: {
        const double rs = s.radius + R, dz = p.z() - s.a.z();
        if (std::abs(dz) > rs) break;
        const ArcKind kind = DiscCos(rho, ls.rho_a, std::sqrt(rs * rs - dz * dz), c);
        if (cos_mask(kind, c, ls)) return m;
        break;
      }
      case Method::kVerticalCapsule: {
        const double rs = s.radius + R;
        const double dz = IntervalDistance(p.z(), ls.zlo, ls.zhi);
        if (dz > rs) break;
        const ArcKind kind = DiscCos(rho, ls.rho_a, std::sqrt(rs * rs - dz * dz), c);
        if (cos_mask(kind, c, ls)) return m;
        break;
      }
      case Method::kVerticalCylinder: {
        const double dz = IntervalDistance(p.z(), ls.zlo, ls.zhi);
        if (dz > R) break;
        const ArcKind kind = DiscCos(rho, ls.rho_a, s.radius + std::sqrt(R * R - dz * dz), c);
        if (cos_mask(kind, c, ls)) return m;
        break;
      }
      case Method::kRadialCapsule: {
        const double rs = s.radius + R, dz = p.z() - ls.zlo;
        if (std::abs(dz) > rs) break;
        const ArcKind kind = RadialCos(rho, ls.rho_a, ls.rho_b, std::sqrt(rs * rs - dz * dz), c);
        if (cos_mask(kind, c, ls)) return m;
        break;
      }
      case Method::kHorizontalCapsule: {
        const double rs = s.radius + R, dz = p.z() - s.a.z();
        if (std::abs(dz) > rs) break;
        const double w = std::sqrt(rs * rs - dz * dz);
        const Eigen::Vector2d a2 = s.a.head<2>(), b2 = s.b.head<2>();
        DiscArcs(rho, a2, w, arcs);
        DiscArcs(rho, b2, w, arcs);
        const double len = (b2 - a2).norm();
        if (len > kEps) RectArcs(rho, 0.5 * (a2 + b2), (b2 - a2) / len, 0.5 * len, w, arcs);
        break;
      }
      case Method::kUprightBox: {
        int zc = 0;
        for (int col = 0; col < 3; ++col) {
          if (std::abs(s.rotation(2, col)) > 1 - 1e-12) zc = col;
        }
        const int uc = (zc + 1) % 3, vc = (zc + 2) % 3;
        const double excess = std::abs(p.z() - s.a.z()) - s.half[zc];
        if (excess > R) break;
        const double w = excess <= 0 ? R : std::sqrt(R * R - excess * excess);
        const Eigen::Vector2d u = s.rotation.col(uc).head<2>().normalized();
        const Eigen::Vector2d v = s.rotation.col(vc).head<2>().normalized();
        const double hu = s.half[uc], hv = s.half[vc];
        const Eigen::Vector2d ctr = s.a.head<2>();
        // rect (+) disc(w) = two expanded rectangles and four corner discs. RectArcs takes the
        // second axis as u rotated by +90 degrees; a mirrored v only swaps the sides.
        RectArcs(rho, ctr, u, hu + w, hv, arcs);
        RectArcs(rho, ctr, u, hu, hv + w, arcs);
        for (int sx = -1; sx <= 1; sx += 2) {
          for (int sy = -1; sy <= 1; sy += 2)
            DiscArcs(rho, ctr + sx * hu * u + sy * hv * v, w, arcs);
        }
        break;
      }
      default: {
        AxisMask one;
        for (int i = 0; i < lv.axis.cells; ++i) {
          const double psi = lv.centers[static_cast<size_t>(i)] + lv.offset;
          const double cs = std::cos(psi), sn = std::sin(psi);
          const Eigen::Vector3d pb(cs * p.x() + sn * p.y(), -sn * p.x() + cs * p.y(), p.z());
          if (robot::DistanceToPoint(s, pb) <= radius) one.Set(i);
        }
        m |= one;
      }
    }
    if (arcs.all) {
      m.SetRange(0, lv.axis.cells - 1);
      return m;
    }
    if (arcs.n > 0 && !have_phi) {
      phi = std::atan2(p.y(), p.x());
      have_phi = true;
    }
    for (int i = 0; i < arcs.n; ++i) {
      const auto [lo, hi] = arcs.arc[i];
      AngleIntervalToMask(lv, phi - hi - lv.offset, phi - lo - lv.offset, m);
    }
    arcs.n = 0;
  }
  return m;
}

void CellProjector::Recurse(int level, const Eigen::Vector3d& p, double radius, uint32_t prefix,
                            std::vector<Run>& out) const {
  const Level& lv = levels_[static_cast<size_t>(level)];
  const AxisMask hit = SolveLevel(level, p, radius);
  const bool last = level + 1 == static_cast<int>(levels_.size());
  const AxisMask reach = last ? AxisMask{} : ReachMask(level, p, radius);
  const uint32_t n = static_cast<uint32_t>(lv.axis.cells);
  const uint32_t base = prefix * n;
  // Visit only the set bits of hit | reach, in index order; consecutive hits form one run.
  for (uint32_t w = 0; w * 64 < n; ++w) {
    uint64_t h = hit.w[w];
    uint64_t pending = h | reach.w[w];
    while (pending != 0) {
      const uint32_t b = static_cast<uint32_t>(__builtin_ctzll(pending));
      const uint32_t i = w * 64 + b;
      if ((h >> b) & 1U) {
        const uint64_t ones = ~(h >> b);  // length of the run of hits starting at b
        const uint32_t len = ones == 0 ? 64 - b : static_cast<uint32_t>(__builtin_ctzll(ones));
        AppendRun(out, (base + i) * lv.stride, len * lv.stride);
        const uint64_t clear = len + b >= 64 ? ~uint64_t{0} << b : ((uint64_t{1} << len) - 1) << b;
        h &= ~clear;
        pending &= ~clear;
        continue;
      }
      pending &= pending - 1;
      const Eigen::Vector3d pn = lv.inv_rot[i] * (p - lv.inv_trans[i]);
      Recurse(level + 1, pn, radius, base + i, out);
    }
  }
}

void CellProjector::ProjectPoint(const Eigen::Vector3d& p0, double radius,
                                 std::vector<Run>& out) const {
  for (const Shape& s : static_shapes_) {
    if (robot::DistanceToPoint(s, p0) <= radius + kEps) {
      out.push_back({0, static_cast<uint32_t>(ccells_)});
      return;
    }
  }
  if (levels_.empty() || levels_[0].bound_r < 0) return;
  const double dz = p0.z() - levels_[0].bound_z, reach = levels_[0].bound_r + radius;
  if (p0.x() * p0.x() + p0.y() * p0.y() + dz * dz > reach * reach) return;
  Recurse(0, p0, radius, 0, out);
}

void CellProjector::Project(int64_t cell, std::vector<Run>& out) const {
  ProjectPoint(grid_.Center(cell), grid_.CircumRadius(), out);
}

}  // namespace ilot::lut
