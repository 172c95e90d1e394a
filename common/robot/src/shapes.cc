#include "ilot/robot/shapes.h"

#include <algorithm>
#include <cmath>

namespace ilot::robot {

std::string_view ShapeTypeName(ShapeType t) {
  switch (t) {
    case ShapeType::kSphere:
      return "sphere";
    case ShapeType::kCapsule:
      return "capsule";
    case ShapeType::kCylinder:
      return "cylinder";
    case ShapeType::kBox:
      return "box";
  }
  return "?";
}

Shape Shape::Sphere(const Eigen::Vector3d& c, double r) {
  Shape s;
  s.type = ShapeType::kSphere;
  s.a = c;
  s.radius = r;
  return s;
}

Shape Shape::Capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) {
  Shape s;
  s.type = ShapeType::kCapsule;
  s.a = a;
  s.b = b;
  s.radius = r;
  return s;
}

Shape Shape::Cylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) {
  Shape s = Capsule(a, b, r);
  s.type = ShapeType::kCylinder;
  return s;
}

Shape Shape::Box(const Eigen::Vector3d& c, const Eigen::Vector3d& half,
                 const Eigen::Matrix3d& rotation) {
  Shape s;
  s.type = ShapeType::kBox;
  s.a = c;
  s.half = half;
  s.rotation = rotation;
  return s;
}

Shape Shape::Transformed(const Eigen::Isometry3d& X_GF) const {
  Shape s = *this;
  s.a = X_GF * a;
  s.b = X_GF * b;
  s.rotation = X_GF.linear() * rotation;
  return s;
}

Eigen::Vector3d Shape::BoundingCenter() const {
  switch (type) {
    case ShapeType::kSphere:
    case ShapeType::kBox:
      return a;
    case ShapeType::kCapsule:
    case ShapeType::kCylinder:
      return 0.5 * (a + b);
  }
  return a;
}

double Shape::BoundingRadius() const {
  switch (type) {
    case ShapeType::kSphere:
      return radius;
    case ShapeType::kBox:
      return half.norm();
    case ShapeType::kCapsule:
      return 0.5 * (b - a).norm() + radius;
    case ShapeType::kCylinder:
      return std::hypot(0.5 * (b - a).norm(), radius);
  }
  return 0;
}

double Shape::BoundingRadiusAboutOrigin() const {
  switch (type) {
    case ShapeType::kSphere:
      return a.norm() + radius;
    case ShapeType::kBox:
      return a.norm() + half.norm();
    case ShapeType::kCapsule:
    case ShapeType::kCylinder:
      return std::max(a.norm(), b.norm()) + radius;
  }
  return 0;
}

double PointSegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                            const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

double DistanceToPoint(const Shape& s, const Eigen::Vector3d& p) {
  switch (s.type) {
    case ShapeType::kSphere:
      return std::max(0.0, (p - s.a).norm() - s.radius);
    case ShapeType::kCapsule:
      return std::max(0.0, PointSegmentDistance(p, s.a, s.b) - s.radius);
    case ShapeType::kCylinder: {
      const Eigen::Vector3d ab = s.b - s.a;
      const double len = ab.norm();
      const Eigen::Vector3d u = len > 0 ? Eigen::Vector3d(ab / len) : Eigen::Vector3d::UnitZ();
      const double t = (p - s.a).dot(u);
      const double radial = (p - s.a - t * u).norm();
      const double dr = std::max(0.0, radial - s.radius);
      const double dt = t < 0 ? -t : (t > len ? t - len : 0.0);
      return std::hypot(dr, dt);
    }
    case ShapeType::kBox: {
      const Eigen::Vector3d local = s.rotation.transpose() * (p - s.a);
      const Eigen::Vector3d excess = (local.cwiseAbs() - s.half).cwiseMax(0.0);
      return excess.norm();
    }
  }
  return 0;
}

}  // namespace ilot::robot
