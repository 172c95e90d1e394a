#include "ilot/scene/workspace_clearance.h"

#include <fcl/fcl.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "ilot/robot/fcl_geometry.h"
#include "ilot/trajectory/trajectory.h"

namespace ilot::scene {
namespace {

struct Geom {
  std::shared_ptr<fcl::CollisionGeometryd> geom;
  Eigen::Isometry3d X_SG = Eigen::Isometry3d::Identity();  ///< FCL geometry in the shape's frame
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double bound = 0;  ///< bounding radius
};

/// FCL geometry of a shape (in the frame the shape is expressed in).
Geom MakeGeom(const robot::Shape& s) {
  Geom g;
  g.center = s.BoundingCenter();
  g.bound = s.BoundingRadius();
  const robot::FclShape f = robot::ToFcl(s);
  g.geom = f.geom;
  g.X_SG = f.X_FG;
  return g;
}

}  // namespace

struct WorkspaceClearance::Impl {
  const robot::RobotModel* robot = nullptr;
  Eigen::Isometry3d X_0W = Eigen::Isometry3d::Identity();
  std::vector<Geom> objects;
};

WorkspaceClearance::WorkspaceClearance(const robot::RobotModel& robot, const Scene& scene,
                                       ClearanceOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->robot = &robot;
  impl_->X_0W = robot.X_W0().inverse();
  for (const SceneObject& o : scene.objects) {
    if ((o.human && options.humans) || (!o.human && options.obstacles))
      impl_->objects.push_back(MakeGeom(o.shape));
  }
}
WorkspaceClearance::~WorkspaceClearance() = default;
WorkspaceClearance::WorkspaceClearance(WorkspaceClearance&&) noexcept = default;
WorkspaceClearance& WorkspaceClearance::operator=(WorkspaceClearance&&) noexcept = default;

double WorkspaceClearance::MinDistance(const Eigen::VectorXd& q_planning) const {
  double best = std::numeric_limits<double>::infinity();
  if (impl_->objects.empty()) return best;
  const std::vector<double> qp(q_planning.data(), q_planning.data() + q_planning.size());
  const auto shapes = impl_->robot->WorldShapes(impl_->robot->FullConfig(qp));
  for (const robot::Shape& world : shapes) {
    const Geom body = MakeGeom(world.Transformed(impl_->X_0W));
    const fcl::Transform3d X_body(body.X_SG);
    for (const Geom& o : impl_->objects) {
      // Bounding-sphere lower bound: skip pairs that cannot beat the current best.
      const double lower = (body.center - o.center).norm() - body.bound - o.bound;
      if (lower >= best) continue;
      fcl::DistanceRequestd req;
      fcl::DistanceResultd res;
      const double d =
          fcl::distance(body.geom.get(), X_body, o.geom.get(), fcl::Transform3d(o.X_SG), req, res);
      best = std::min(best, std::max(0.0, d));
      if (best == 0) return 0;
    }
  }
  return best;
}

PathClearance WorkspaceClearance::Along(std::span<const Eigen::VectorXd> path,
                                        const std::vector<double>& period) const {
  PathClearance out;
  if (path.empty()) return out;
  std::vector<double> d(path.size()), s(path.size(), 0.0);
  for (size_t i = 0; i < path.size(); ++i) {
    d[i] = MinDistance(path[i]);
    if (i > 0) s[i] = s[i - 1] + trajectory::Diff(path[i - 1], path[i], period).norm();
  }
  out.min_m = *std::min_element(d.begin(), d.end());
  if (path.size() == 1 || s.back() <= 0) {
    out.cumulative_m = d[0];
    return out;
  }
  double integral = 0;
  for (size_t i = 1; i < path.size(); ++i) integral += 0.5 * (d[i] + d[i - 1]) * (s[i] - s[i - 1]);
  out.cumulative_m = integral / s.back();
  return out;
}

}  // namespace ilot::scene
