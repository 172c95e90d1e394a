#include "ilot/sim/sensors.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "intersect.h"

namespace ilot::sim {
namespace {

using V3f = Eigen::Vector3f;
using M3f = Eigen::Matrix3f;
constexpr float kInfF = std::numeric_limits<float>::infinity();

enum class Kind : std::uint8_t { kBox, kCylinder, kSphere, kCapsule };

/// A primitive expressed in a sensor frame S (float), ready for ray casting from S's origin.
struct Prepared {
  Kind kind = Kind::kSphere;
  M3f R_LS = M3f::Identity();              // sensor -> local (box, cylinder)
  V3f o_L = V3f::Zero();                   // sensor origin in the local frame
  V3f p0 = V3f::Zero(), p1 = V3f::Zero();  // sphere centre / capsule ends in S
  V3f half = V3f::Zero();
  float r = 0.0f, h = 0.0f;
  float zmin = 0.0f;  // lower bound of the primitive's z in S
  int index = -1;
  // Conservative pixel rectangle (cameras only).
  int u0 = 0, u1 = -1, v0 = 0, v1 = -1;
};

Prepared Prepare(const Primitive& prim, const Eigen::Isometry3d& X_SW, int index,
                 std::vector<V3f>* corners_S) {
  Prepared p;
  p.index = index;
  corners_S->clear();
  auto local = [&](const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& half) {
    const Eigen::Isometry3d X_SB = X_SW * X_WB;
    p.R_LS = X_SB.linear().transpose().cast<float>();
    p.o_L = (X_SB.inverse().translation()).cast<float>();
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d q((c & 1) ? half.x() : -half.x(), (c & 2) ? half.y() : -half.y(),
                              (c & 4) ? half.z() : -half.z());
      corners_S->push_back((X_SB * q).cast<float>());
    }
  };
  if (const auto* b = std::get_if<Box>(&prim.shape)) {
    p.kind = Kind::kBox;
    p.half = b->half_extents_m.cast<float>();
    local(b->X_WB, b->half_extents_m);
  } else if (const auto* c = std::get_if<Cylinder>(&prim.shape)) {
    p.kind = Kind::kCylinder;
    p.r = static_cast<float>(c->radius_m);
    p.h = static_cast<float>(c->half_height_m);
    local(c->X_WB, Eigen::Vector3d(c->radius_m, c->radius_m, c->half_height_m));
  } else if (const auto* s = std::get_if<Sphere>(&prim.shape)) {
    p.kind = Kind::kSphere;
    p.p0 = (X_SW * s->center_W).cast<float>();
    p.r = static_cast<float>(s->radius_m);
  } else if (const auto* k = std::get_if<Capsule>(&prim.shape)) {
    p.kind = Kind::kCapsule;
    p.p0 = (X_SW * k->a_W).cast<float>();
    p.p1 = (X_SW * k->b_W).cast<float>();
    p.r = static_cast<float>(k->radius_m);
  }
  if (!corners_S->empty()) {
    p.zmin = kInfF;
    for (const V3f& q : *corners_S) p.zmin = std::min(p.zmin, q.z());
  } else if (p.kind == Kind::kSphere) {
    p.zmin = p.p0.z() - p.r;
  } else {
    p.zmin = std::min(p.p0.z(), p.p1.z()) - p.r;
  }
  return p;
}

inline float IntersectPrepared(const Prepared& p, const V3f& d) {
  switch (p.kind) {
    case Kind::kBox:
      return internal::BoxT<float>(p.o_L, p.R_LS * d, p.half);
    case Kind::kCylinder:
      return internal::CylinderT<float>(p.o_L, p.R_LS * d, p.r, p.h);
    case Kind::kSphere:
      return internal::SphereT<float>(p.p0, p.r, V3f::Zero(), d);
    case Kind::kCapsule:
      return internal::CapsuleT<float>(p.p0, p.p1, p.r, V3f::Zero(), d);
  }
  return kInfF;
}

/// Outward normal at a surface point q (sensor frame).
V3f NormalPrepared(const Prepared& p, const V3f& q) {
  switch (p.kind) {
    case Kind::kBox: {
      const V3f l = p.R_LS * q + p.o_L;
      Eigen::Index axis = 0;
      l.cwiseAbs().cwiseQuotient(p.half).maxCoeff(&axis);
      V3f n = V3f::Zero();
      n[axis] = l[axis] >= 0.0f ? 1.0f : -1.0f;
      return p.R_LS.transpose() * n;
    }
    case Kind::kCylinder: {
      const V3f l = p.R_LS * q + p.o_L;
      const float rad = std::hypot(l.x(), l.y());
      V3f n = (std::abs(l.z()) > p.h - 1e-4f || rad < p.r - 1e-4f)
                  ? V3f(0, 0, l.z() >= 0 ? 1.0f : -1.0f)
                  : V3f(l.x() / rad, l.y() / rad, 0.0f);
      return p.R_LS.transpose() * n;
    }
    case Kind::kSphere:
      return (q - p.p0).normalized();
    case Kind::kCapsule: {
      const V3f ab = p.p1 - p.p0;
      const float l2 = ab.squaredNorm();
      const float s = l2 > 1e-12f ? std::clamp((q - p.p0).dot(ab) / l2, 0.0f, 1.0f) : 0.0f;
      return (q - (p.p0 + s * ab)).normalized();
    }
  }
  return V3f::UnitZ();
}

/// Pixel interval covered by the angular interval [phi - a, phi + a] in one image axis.
bool AxisBounds(float x, float z, float radius, float f, float c, int size, int* lo, int* hi) {
  const float dist = std::hypot(x, z);
  if (z <= 1e-3f || dist <= radius) return false;
  const float phi = std::atan2(x, z);
  const float a = std::asin(radius / dist);
  if (phi - a <= -1.55f || phi + a >= 1.55f) return false;
  *lo = std::max(0, static_cast<int>(std::floor(f * std::tan(phi - a) + c)) - 1);
  *hi = std::min(size - 1, static_cast<int>(std::ceil(f * std::tan(phi + a) + c)) + 1);
  return true;
}

void SphereRect(const V3f& c, float r, const PinholeIntrinsics& K, Prepared* p) {
  int u0, u1, v0, v1;
  const float fx = static_cast<float>(K.fx), fy = static_cast<float>(K.fy);
  const float cu = static_cast<float>(K.cu), cv = static_cast<float>(K.cv);
  if (!AxisBounds(c.x(), c.z(), r, fx, cu, K.width, &u0, &u1) ||
      !AxisBounds(c.y(), c.z(), r, fy, cv, K.height, &v0, &v1)) {
    u0 = 0, u1 = K.width - 1, v0 = 0, v1 = K.height - 1;
  }
  p->u0 = std::min(p->u0, u0);
  p->u1 = std::max(p->u1, u1);
  p->v0 = std::min(p->v0, v0);
  p->v1 = std::max(p->v1, v1);
}

void ScreenRect(const std::vector<V3f>& corners, const PinholeIntrinsics& K, Prepared* p) {
  p->u0 = K.width;
  p->u1 = -1;
  p->v0 = K.height;
  p->v1 = -1;
  if (corners.empty()) {
    if (p->kind == Kind::kSphere) {
      SphereRect(p->p0, p->r, K, p);
    } else {
      SphereRect(p->p0, p->r, K, p);
      SphereRect(p->p1, p->r, K, p);
    }
    return;
  }
  float umin = kInfF, umax = -kInfF, vmin = kInfF, vmax = -kInfF;
  for (const V3f& q : corners) {
    if (q.z() <= 1e-3f) {
      p->u0 = 0, p->u1 = K.width - 1, p->v0 = 0, p->v1 = K.height - 1;
      return;
    }
    const float u = static_cast<float>(K.fx) * q.x() / q.z() + static_cast<float>(K.cu);
    const float v = static_cast<float>(K.fy) * q.y() / q.z() + static_cast<float>(K.cv);
    umin = std::min(umin, u), umax = std::max(umax, u);
    vmin = std::min(vmin, v), vmax = std::max(vmax, v);
  }
  p->u0 = std::max(0, static_cast<int>(std::floor(umin)) - 1);
  p->u1 = std::min(K.width - 1, static_cast<int>(std::ceil(umax)) + 1);
  p->v0 = std::max(0, static_cast<int>(std::floor(vmin)) - 1);
  p->v1 = std::min(K.height - 1, static_cast<int>(std::ceil(vmax)) + 1);
}

/// Transforms primitives [first, last) of `scene` into the camera frame and appends those in
/// view to `prep`, nearest first.
void PrepareVisible(const Scene& scene, std::size_t first, std::size_t last,
                    const PinholeIntrinsics& K, const Eigen::Isometry3d& X_CW,
                    std::vector<Prepared>* prep) {
  const std::size_t k0 = prep->size();
  std::vector<V3f> corners;
  for (std::size_t i = first; i < last; ++i) {
    Prepared p = Prepare(scene.primitives()[i], X_CW, static_cast<int>(i), &corners);
    ScreenRect(corners, K, &p);
    if (p.u1 < p.u0 || p.v1 < p.v0) continue;
    // Entirely behind the camera?
    if (!corners.empty()) {
      bool behind = true;
      for (const V3f& q : corners) behind = behind && q.z() <= 0.0f;
      if (behind) continue;
    } else if (std::max(p.p0.z(), p.p1.z()) + p.r <= 0.0f) {
      continue;
    }
    prep->push_back(p);
  }
  std::sort(prep->begin() + static_cast<std::ptrdiff_t>(k0), prep->end(),
            [](const Prepared& a, const Prepared& b) { return a.zmin < b.zmin; });
}

/// Draws prep[k0..] into z-depth and primitive images (index into prep) that hold the nearer
/// primitives already drawn.
void Rasterise(const std::vector<Prepared>& prep, std::size_t k0, const PinholeIntrinsics& K,
               float* dep, int* pr) {
  std::vector<float> xs(static_cast<std::size_t>(K.width)), ys(static_cast<std::size_t>(K.height));
  for (int u = 0; u < K.width; ++u) xs[u] = static_cast<float>((u - K.cu) / K.fx);
  for (int v = 0; v < K.height; ++v) ys[v] = static_cast<float>((v - K.cv) / K.fy);
  for (std::size_t k = k0; k < prep.size(); ++k) {
    const Prepared& p = prep[k];
    for (int v = p.v0; v <= p.v1; ++v) {
      const std::size_t row = static_cast<std::size_t>(v) * K.width;
      for (int u = p.u0; u <= p.u1; ++u) {
        float& best = dep[row + u];
        if (best <= p.zmin) continue;
        const float t = IntersectPrepared(p, V3f(xs[u], ys[v], 1.0f));
        if (t < best) {
          best = t;
          pr[row + u] = static_cast<int>(k);
        }
      }
    }
  }
}

}  // namespace

namespace internal {
/// The static primitives of the scene `id` as one camera sees them.
struct CastCache {
  std::uint64_t id = 0;
  std::vector<float> depth;
  std::vector<int> prim;
  std::vector<Prepared> prep;
  // A frame's working buffers, kept between frames (no allocation and page faults per frame).
  std::vector<float> frame_depth;
  std::vector<int> frame_prim;
  std::vector<Prepared> frame_prep;
};
CastCacheHandle::CastCacheHandle() : cache_(std::make_unique<CastCache>()) {}
CastCacheHandle::~CastCacheHandle() = default;
CastCacheHandle::CastCacheHandle(const CastCacheHandle&) : CastCacheHandle() {}
CastCacheHandle& CastCacheHandle::operator=(const CastCacheHandle&) {
  cache_ = std::make_unique<CastCache>();
  return *this;
}
CastCacheHandle::CastCacheHandle(CastCacheHandle&&) noexcept = default;
CastCacheHandle& CastCacheHandle::operator=(CastCacheHandle&&) noexcept = default;
}  // namespace internal

namespace {

/// Casts every pixel of a pinhole camera: z-depth (inf if none) and the primitive seen per pixel
/// (an index into prep). The scene's static primitives come from `cache` when it holds them.
void CastImage(const Scene& scene, const PinholeIntrinsics& K, const Eigen::Isometry3d& X_WC,
               internal::CastCache* cache, std::vector<float>* depth, std::vector<int>* prim,
               std::vector<Prepared>* prep) {
  const std::size_t n = static_cast<std::size_t>(K.width) * K.height;
  const Eigen::Isometry3d X_CW = X_WC.inverse();
  const std::size_t first_dynamic =
      cache != nullptr && scene.static_id() != 0 ? scene.static_count() : 0;
  if (first_dynamic > 0) {
    if (cache->id != scene.static_id()) {
      cache->prep.clear();
      PrepareVisible(scene, 0, first_dynamic, K, X_CW, &cache->prep);
      cache->depth.assign(n, kInfF);
      cache->prim.assign(n, -1);
      Rasterise(cache->prep, 0, K, cache->depth.data(), cache->prim.data());
      cache->id = scene.static_id();
    }
    *depth = cache->depth;
    *prim = cache->prim;
    *prep = cache->prep;
  } else {
    depth->assign(n, kInfF);
    prim->assign(n, -1);
    prep->clear();
  }
  const std::size_t k0 = prep->size();
  PrepareVisible(scene, first_dynamic, scene.size(), K, X_CW, prep);
  Rasterise(*prep, k0, K, depth->data(), prim->data());
}

constexpr int kGaussTable = 4096;
const std::array<float, kGaussTable>& GaussTable() {
  static const std::array<float, kGaussTable> table = [] {
    std::array<float, kGaussTable> t{};
    // Inverse CDF at stratified quantiles (deterministic, symmetric, mean 0).
    for (int i = 0; i < kGaussTable; ++i) {
      const double q = (i + 0.5) / kGaussTable;
      double lo = -6.0, hi = 6.0;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < q)
          lo = mid;
        else
          hi = mid;
      }
      t[i] = static_cast<float>(0.5 * (lo + hi));
    }
    return t;
  }();
  return table;
}

}  // namespace

std::optional<Eigen::Isometry3d> CameraLookAt(const Eigen::Vector3d& eye,
                                              const Eigen::Vector3d& target) {
  if ((target - eye).norm() < 1e-6) return std::nullopt;
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x_raw = z.cross(Eigen::Vector3d::UnitZ());
  if (x_raw.norm() < 1e-3) return std::nullopt;
  const Eigen::Vector3d x = x_raw.normalized();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = z.cross(x);
  X.linear().col(2) = z;
  X.translation() = eye;
  return X;
}

std::uint64_t NoiseStream::Next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
float NoiseStream::Uniform() { return static_cast<float>(Next() >> 40) * (1.0f / 16777216.0f); }
float NoiseStream::Gaussian() { return GaussTable()[Next() >> 52]; }

int LidarConfig::num_beams() const {
  return static_cast<int>(
             std::floor((angle_max_rad - angle_min_rad) / angle_increment_rad + 1e-9)) +
         1;
}

DepthCamera::DepthCamera(DepthCameraConfig config)
    : config_(std::move(config)), noise_(config_.seed) {}

void DepthCamera::RenderTruth(const Scene& scene, DepthImage* depth,
                              std::vector<int>* primitive) const {
  Cast(scene, nullptr, depth, primitive);
}

void DepthCamera::Cast(const Scene& scene, internal::CastCache* cache, DepthImage* depth,
                       std::vector<int>* primitive) const {
  const PinholeIntrinsics& K = config_.K;
  std::vector<Prepared> own_prep;
  std::vector<int> own_local;
  std::vector<Prepared>& prep = cache != nullptr ? cache->frame_prep : own_prep;
  std::vector<int>& local = cache != nullptr ? cache->frame_prim : own_local;
  depth->width = K.width;
  depth->height = K.height;
  CastImage(scene, K, config_.X_WC, cache, &depth->depth_m, &local, &prep);
  if (primitive) primitive->assign(local.size(), -1);
  const float max_r = static_cast<float>(config_.max_range_m);
  for (int v = 0; v < K.height; ++v) {
    const float y = static_cast<float>((v - K.cv) / K.fy);
    for (int u = 0; u < K.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
      float& z = depth->depth_m[i];
      if (local[i] < 0) {
        z = 0.0f;
        continue;
      }
      const float x = static_cast<float>((u - K.cu) / K.fx);
      if (z * std::sqrt(1.0f + x * x + y * y) > max_r) {
        z = 0.0f;
        continue;
      }
      if (primitive) (*primitive)[i] = prep[local[i]].index;
    }
  }
}

DepthImage DepthCamera::Render(const Scene& scene) {
  DepthImage img;
  Cast(scene, cache_.get(), &img, nullptr);
  const float sigma = static_cast<float>(config_.noise_stddev_m);
  const float drop = static_cast<float>(config_.dropout_probability);
  for (float& z : img.depth_m) {
    if (z <= 0.0f) continue;
    if (drop > 0.0f && noise_.Uniform() < drop) {
      z = 0.0f;
      continue;
    }
    if (sigma > 0.0f) z = std::max(0.01f, z + sigma * noise_.Gaussian());
  }
  return img;
}

cv::Mat RgbCamera::Render(const Scene& scene) {
  const PinholeIntrinsics& K = config_.K;
  std::vector<Prepared>& prep = cache_.get()->frame_prep;
  std::vector<float>& depth = cache_.get()->frame_depth;
  std::vector<int>& local = cache_.get()->frame_prim;
  CastImage(scene, K, config_.X_WC, cache_.get(), &depth, &local, &prep);
  cv::Mat img(K.height, K.width, CV_8UC3, cv::Scalar(0, 0, 0));
  const float max_r = static_cast<float>(config_.max_range_m);
  for (int v = 0; v < K.height; ++v) {
    const float y = static_cast<float>((v - K.cv) / K.fy);
    auto* row = img.ptr<cv::Vec3b>(v);
    for (int u = 0; u < K.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
      if (local[i] < 0) continue;
      const float x = static_cast<float>((u - K.cu) / K.fx);
      const V3f d(x, y, 1.0f);
      if (depth[i] * d.norm() > max_r) continue;
      const Prepared& p = prep[local[i]];
      const V3f n = NormalPrepared(p, depth[i] * d);
      const float shade = 0.3f + 0.7f * std::abs(n.dot(d.normalized()));
      const Rgb& c = scene.primitives()[p.index].colour;
      row[u] =
          cv::Vec3b(static_cast<std::uint8_t>(c.b * shade), static_cast<std::uint8_t>(c.g * shade),
                    static_cast<std::uint8_t>(c.r * shade));
    }
  }
  return img;
}

Lidar::Lidar(LidarConfig config) : config_(std::move(config)), noise_(config_.seed) {}

void Lidar::RenderTruth(const Scene& scene, LidarScan* scan, std::vector<int>* primitive) const {
  const int n = config_.num_beams();
  scan->angle_min_rad = config_.angle_min_rad;
  scan->angle_increment_rad = config_.angle_increment_rad;
  scan->ranges_m.assign(n, 0.0f);
  if (primitive) primitive->assign(n, -1);
  const Eigen::Isometry3d X_LW = config_.X_WL.inverse();
  std::vector<Prepared> prep;
  std::vector<V3f> corners;
  const float max_r = static_cast<float>(config_.max_range_m);
  for (std::size_t i = 0; i < scene.size(); ++i) {
    const auto [c_W, radius] = BoundingSphere(scene.primitives()[i].shape);
    const Eigen::Vector3d c_L = X_LW * c_W;
    if (std::abs(c_L.z()) > radius || c_L.head<2>().norm() - radius > config_.max_range_m) continue;
    prep.push_back(Prepare(scene.primitives()[i], X_LW, static_cast<int>(i), &corners));
  }
  for (int b = 0; b < n; ++b) {
    const double a = config_.angle_min_rad + b * config_.angle_increment_rad;
    const V3f d(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), 0.0f);
    float best = kInfF;
    int hit = -1;
    for (const Prepared& p : prep) {
      const float t = IntersectPrepared(p, d);
      if (t < best) best = t, hit = p.index;
    }
    if (hit >= 0 && best <= max_r) {
      scan->ranges_m[b] = best;
      if (primitive) (*primitive)[b] = hit;
    }
  }
}

LidarScan Lidar::Render(const Scene& scene) {
  LidarScan scan;
  RenderTruth(scene, &scan, nullptr);
  const float sigma = static_cast<float>(config_.noise_stddev_m);
  const float drop = static_cast<float>(config_.dropout_probability);
  for (float& r : scan.ranges_m) {
    if (r <= 0.0f) continue;
    if (drop > 0.0f && noise_.Uniform() < drop) {
      r = 0.0f;
      continue;
    }
    if (sigma > 0.0f) r = std::max(0.01f, r + sigma * noise_.Gaussian());
  }
  return scan;
}

}  // namespace ilot::sim
