#include "ilot/sim/scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "intersect.h"

namespace ilot::sim {
namespace {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

Eigen::Vector3d ClosestOnSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                 const Eigen::Vector3d& p) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  if (l2 < 1e-18) return a;
  const double s = std::clamp((p - a).dot(ab) / l2, 0.0, 1.0);
  return a + s * ab;
}

}  // namespace

bool Contains(const Shape& shape, const Eigen::Vector3d& p_W, double inflate_m) {
  return std::visit(
      Overloaded{
          [&](const Box& b) {
            const Eigen::Vector3d p_B = b.X_WB.inverse() * p_W;
            return (p_B.cwiseAbs().array() <= (b.half_extents_m.array() + inflate_m)).all();
          },
          [&](const Cylinder& c) {
            const Eigen::Vector3d p_B = c.X_WB.inverse() * p_W;
            const double rr = c.radius_m + inflate_m;
            return std::abs(p_B.z()) <= c.half_height_m + inflate_m &&
                   p_B.head<2>().squaredNorm() <= rr * rr;
          },
          [&](const Sphere& s) {
            const double rr = s.radius_m + inflate_m;
            return (p_W - s.center_W).squaredNorm() <= rr * rr;
          },
          [&](const Capsule& c) {
            const double rr = c.radius_m + inflate_m;
            return (p_W - ClosestOnSegment(c.a_W, c.b_W, p_W)).squaredNorm() <= rr * rr;
          },
      },
      shape);
}

std::optional<double> Intersect(const Shape& shape, const Eigen::Vector3d& o_W,
                                const Eigen::Vector3d& d_W, double t_max) {
  using internal::V3;
  const double t = std::visit(
      Overloaded{
          [&](const Box& b) {
            const Eigen::Isometry3d X_BW = b.X_WB.inverse();
            return internal::BoxT<double>(X_BW * o_W, X_BW.linear() * d_W, b.half_extents_m);
          },
          [&](const Cylinder& c) {
            const Eigen::Isometry3d X_BW = c.X_WB.inverse();
            return internal::CylinderT<double>(X_BW * o_W, X_BW.linear() * d_W, c.radius_m,
                                               c.half_height_m);
          },
          [&](const Sphere& s) {
            return internal::SphereT<double>(s.center_W, s.radius_m, o_W, d_W);
          },
          [&](const Capsule& c) {
            return internal::CapsuleT<double>(c.a_W, c.b_W, c.radius_m, o_W, d_W);
          },
      },
      shape);
  if (!(t <= t_max)) return std::nullopt;
  return t;
}

Eigen::Vector3d NormalAt(const Shape& shape, const Eigen::Vector3d& p_W) {
  return std::visit(
      Overloaded{
          [&](const Box& b) -> Eigen::Vector3d {
            const Eigen::Vector3d p_B = b.X_WB.inverse() * p_W;
            Eigen::Index axis = 0;
            (p_B.cwiseAbs().cwiseQuotient(b.half_extents_m)).maxCoeff(&axis);
            Eigen::Vector3d n_B = Eigen::Vector3d::Zero();
            n_B[axis] = p_B[axis] >= 0 ? 1.0 : -1.0;
            return b.X_WB.linear() * n_B;
          },
          [&](const Cylinder& c) -> Eigen::Vector3d {
            const Eigen::Vector3d p_B = c.X_WB.inverse() * p_W;
            Eigen::Vector3d n_B;
            if (std::abs(std::abs(p_B.z()) - c.half_height_m) < 1e-6 ||
                p_B.head<2>().norm() < c.radius_m - 1e-6) {
              n_B = Eigen::Vector3d(0, 0, p_B.z() >= 0 ? 1.0 : -1.0);
            } else {
              n_B = Eigen::Vector3d(p_B.x(), p_B.y(), 0).normalized();
            }
            return c.X_WB.linear() * n_B;
          },
          [&](const Sphere& s) -> Eigen::Vector3d { return (p_W - s.center_W).normalized(); },
          [&](const Capsule& c) -> Eigen::Vector3d {
            return (p_W - ClosestOnSegment(c.a_W, c.b_W, p_W)).normalized();
          },
      },
      shape);
}

std::pair<Eigen::Vector3d, double> BoundingSphere(const Shape& shape) {
  return std::visit(Overloaded{
                        [](const Box& b) {
                          return std::pair<Eigen::Vector3d, double>{b.X_WB.translation(),
                                                                    b.half_extents_m.norm()};
                        },
                        [](const Cylinder& c) {
                          return std::pair<Eigen::Vector3d, double>{
                              c.X_WB.translation(), std::hypot(c.radius_m, c.half_height_m)};
                        },
                        [](const Sphere& s) {
                          return std::pair<Eigen::Vector3d, double>{s.center_W, s.radius_m};
                        },
                        [](const Capsule& c) {
                          return std::pair<Eigen::Vector3d, double>{
                              0.5 * (c.a_W + c.b_W), 0.5 * (c.b_W - c.a_W).norm() + c.radius_m};
                        },
                    },
                    shape);
}

int Scene::Add(Primitive primitive) {
  primitives_.push_back(std::move(primitive));
  return static_cast<int>(primitives_.size()) - 1;
}

int Scene::AddBox(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& half_extents_m, Label label,
                  Rgb colour, int object_id) {
  return Add({Box{X_WB, half_extents_m}, label, colour, object_id});
}
int Scene::AddCylinder(const Eigen::Isometry3d& X_WB, double radius_m, double half_height_m,
                       Label label, Rgb colour, int object_id) {
  return Add({Cylinder{X_WB, radius_m, half_height_m}, label, colour, object_id});
}
int Scene::AddSphere(const Eigen::Vector3d& center_W, double radius_m, Label label, Rgb colour,
                     int object_id) {
  return Add({Sphere{center_W, radius_m}, label, colour, object_id});
}
int Scene::AddCapsule(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W, double radius_m,
                      Label label, Rgb colour, int object_id) {
  return Add({Capsule{a_W, b_W, radius_m}, label, colour, object_id});
}

void Scene::Truncate(std::size_t size) {
  if (size < primitives_.size()) primitives_.resize(size);
  if (size < static_count_) static_count_ = 0, static_id_ = 0;
}

void Scene::MarkStatic() {
  static std::atomic<std::uint64_t> next_id{0};
  static_count_ = primitives_.size();
  static_id_ = ++next_id;
}

std::optional<Hit> Scene::Raycast(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W,
                                  double t_max) const {
  std::optional<Hit> best;
  for (std::size_t i = 0; i < primitives_.size(); ++i) {
    const std::optional<double> t = Intersect(primitives_[i].shape, o_W, d_W, t_max);
    if (t && (!best || *t < best->t_m)) {
      best = Hit{*t, static_cast<int>(i), Eigen::Vector3d::UnitZ()};
    }
  }
  if (best) best->normal_W = NormalAt(primitives_[best->primitive].shape, o_W + best->t_m * d_W);
  return best;
}

int Scene::FindContaining(const Eigen::Vector3d& p_W, std::optional<Label> label,
                          double inflate_m) const {
  for (std::size_t i = 0; i < primitives_.size(); ++i) {
    if (label && primitives_[i].label != *label) continue;
    if (Contains(primitives_[i].shape, p_W, inflate_m)) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace ilot::sim
