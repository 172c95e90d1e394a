// Collision primitives attached to robot link frames: spheres, capsules, cylinders, boxes.
// All lengths in metres. Poses are Eigen::Isometry3d (X_FS = pose of S in frame F).
//   Shape s = Shape::Capsule({0, 0, 0}, {0, 0, 0.36}, 0.06);
//   double d = DistanceToPoint(s.Transformed(X_WF), p_W);  // 0 inside
#pragma once
#include <Eigen/Geometry>
#include <string>

namespace ilot::robot {

enum class ShapeType { kSphere, kCapsule, kCylinder, kBox };

std::string_view ShapeTypeName(ShapeType t);

struct Shape {
  ShapeType type = ShapeType::kSphere;
  /// sphere: centre; capsule/cylinder: first axis end; box: centre.
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  /// capsule/cylinder: second axis end (unused otherwise).
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius = 0;                                       ///< sphere/capsule/cylinder
  Eigen::Vector3d half = Eigen::Vector3d::Zero();          ///< box half extents (box frame)
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< box axes in the frame

  static Shape Sphere(const Eigen::Vector3d& c, double r);
  static Shape Capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r);
  static Shape Cylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r);
  static Shape Box(const Eigen::Vector3d& c, const Eigen::Vector3d& half,
                   const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity());

  /// The same shape expressed in another frame: X_GF maps this shape's frame F into G.
  [[nodiscard]] Shape Transformed(const Eigen::Isometry3d& X_GF) const;
  /// Radius of a ball around the frame origin that contains the shape.
  [[nodiscard]] double BoundingRadiusAboutOrigin() const;
  /// Bounding sphere centre and radius.
  [[nodiscard]] Eigen::Vector3d BoundingCenter() const;
  [[nodiscard]] double BoundingRadius() const;
};

/// Euclidean distance from point p to the shape (0 if p is inside). Same frame for both.
double DistanceToPoint(const Shape& s, const Eigen::Vector3d& p);

/// Distance from p to the segment [a, b].
double PointSegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                            const Eigen::Vector3d& b);

}  // namespace ilot::robot
