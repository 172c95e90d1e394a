// Ray/primitive kernels shared by Scene (double) and the sensor casters (float). Every kernel
// returns the smallest t > eps at which o + t d crosses the surface (entry, or exit when o is
// inside), or +infinity. d need not be unit length: t is in units of |d|.
#pragma once
#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace ilot::sim::internal {

template <typename S>
using V3 = Eigen::Matrix<S, 3, 1>;

template <typename S>
constexpr S kInf = std::numeric_limits<S>::infinity();

template <typename S>
inline S Eps() {
  return static_cast<S>(1e-5);
}

template <typename S>
inline S SphereT(const V3<S>& c, S r, const V3<S>& o, const V3<S>& d) {
  const V3<S> oc = o - c;
  const S a = d.dot(d);
  const S b = oc.dot(d);
  const S cc = oc.dot(oc) - r * r;
  const S h = b * b - a * cc;
  if (h < S(0)) return kInf<S>;
  const S sq = std::sqrt(h);
  S t = (-b - sq) / a;
  if (t > Eps<S>()) return t;
  t = (-b + sq) / a;
  return t > Eps<S>() ? t : kInf<S>;
}

/// Box centred at the local origin; o, d already in the box frame.
template <typename S>
inline S BoxT(const V3<S>& o, const V3<S>& d, const V3<S>& half) {
  S tmin = -kInf<S>, tmax = kInf<S>;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < S(1e-12)) {
      if (std::abs(o[i]) > half[i]) return kInf<S>;
      continue;
    }
    const S inv = S(1) / d[i];
    S t0 = (-half[i] - o[i]) * inv;
    S t1 = (half[i] - o[i]) * inv;
    if (t0 > t1) std::swap(t0, t1);
    tmin = t0 > tmin ? t0 : tmin;
    tmax = t1 < tmax ? t1 : tmax;
  }
  if (tmax < tmin || tmax <= Eps<S>()) return kInf<S>;
  return tmin > Eps<S>() ? tmin : tmax;
}

/// Cylinder along local z, centred at the origin; o, d in the cylinder frame.
template <typename S>
inline S CylinderT(const V3<S>& o, const V3<S>& d, S r, S h) {
  S best = kInf<S>;
  const S a = d.x() * d.x() + d.y() * d.y();
  if (a > S(1e-12)) {
    const S b = o.x() * d.x() + o.y() * d.y();
    const S c = o.x() * o.x() + o.y() * o.y() - r * r;
    const S disc = b * b - a * c;
    if (disc >= S(0)) {
      const S sq = std::sqrt(disc);
      for (S t : {(-b - sq) / a, (-b + sq) / a}) {
        if (t > Eps<S>() && t < best && std::abs(o.z() + t * d.z()) <= h) best = t;
      }
    }
  }
  if (std::abs(d.z()) > S(1e-12)) {
    for (S zc : {-h, h}) {
      const S t = (zc - o.z()) / d.z();
      if (t > Eps<S>() && t < best) {
        const S x = o.x() + t * d.x(), y = o.y() + t * d.y();
        if (x * x + y * y <= r * r) best = t;
      }
    }
  }
  return best;
}

template <typename S>
inline S CapsuleT(const V3<S>& pa, const V3<S>& pb, S r, const V3<S>& o, const V3<S>& d) {
  S best = SphereT<S>(pa, r, o, d);
  const S tb = SphereT<S>(pb, r, o, d);
  if (tb < best) best = tb;
  const V3<S> ba = pb - pa;
  const S baba = ba.dot(ba);
  if (baba < S(1e-12)) return best;
  const V3<S> oa = o - pa;
  const S bard = ba.dot(d), baoa = ba.dot(oa), rdoa = d.dot(oa), oaoa = oa.dot(oa);
  const S dd = d.dot(d);
  const S a = baba * dd - bard * bard;
  if (a < S(1e-12)) return best;
  const S b = baba * rdoa - baoa * bard;
  const S c = baba * oaoa - baoa * baoa - r * r * baba;
  const S h = b * b - a * c;
  if (h < S(0)) return best;
  const S sq = std::sqrt(h);
  for (S t : {(-b - sq) / a, (-b + sq) / a}) {
    const S y = baoa + t * bard;
    if (t > Eps<S>() && t < best && y > S(0) && y < baba) best = t;
  }
  return best;
}

}  // namespace ilot::sim::internal
