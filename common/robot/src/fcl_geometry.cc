#include "ilot/robot/fcl_geometry.h"

namespace ilot::robot {

FclShape ToFcl(const Shape& s) {
  FclShape g;
  switch (s.type) {
    case ShapeType::kSphere:
      g.geom = std::make_shared<fcl::Sphered>(s.radius);
      g.X_FG.translation() = s.a;
      break;
    case ShapeType::kCapsule:
    case ShapeType::kCylinder: {
      const Eigen::Vector3d ab = s.b - s.a;
      const double len = ab.norm();
      if (len < 1e-12) {
        g.geom = std::make_shared<fcl::Sphered>(s.radius);
      } else if (s.type == ShapeType::kCapsule) {
        g.geom = std::make_shared<fcl::Capsuled>(s.radius, len);
      } else {
        g.geom = std::make_shared<fcl::Cylinderd>(s.radius, len);
      }
      g.X_FG.translation() = 0.5 * (s.a + s.b);
      if (len >= 1e-12) {
        g.X_FG.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ab / len)
                              .toRotationMatrix();
      }
      break;
    }
    case ShapeType::kBox:
      g.geom = std::make_shared<fcl::Boxd>(2 * s.half);
      g.X_FG.translation() = s.a;
      g.X_FG.linear() = s.rotation;
      break;
  }
  return g;
}

}  // namespace ilot::robot
