// FCL collision geometry of a robot shape (exact primitive tests and distances: the brute-force
// LUT reference and workspace clearances use it).
//   FclShape g = ToFcl(shape);  // geometry + its pose in the shape's frame
//   fcl::collide(g.geom.get(), fcl::Transform3d(X_WF * g.X_FG), ...);
#pragma once
#include <fcl/fcl.h>

#include <memory>

#include "ilot/robot/shapes.h"

namespace ilot::robot {

struct FclShape {
  std::shared_ptr<fcl::CollisionGeometryd> geom;
  Eigen::Isometry3d X_FG = Eigen::Isometry3d::Identity();  ///< FCL geometry in the shape's frame
};

/// Sphere, capsule, cylinder (a zero-length capsule or cylinder becomes a sphere) or box.
FclShape ToFcl(const Shape& s);

}  // namespace ilot::robot
