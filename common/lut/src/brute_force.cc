#include "ilot/lut/brute_force.h"

#include <fcl/fcl.h>

#include <memory>

#include "ilot/robot/fcl_geometry.h"

namespace ilot::lut {

struct BruteForce::Impl {
  const robot::RobotModel& robot;
  grid::WorkspaceGrid grid;
  std::vector<std::vector<robot::Shape>> shapes;  // per planning frame
  struct Geom {
    std::shared_ptr<fcl::CollisionGeometryd> geom;
    Eigen::Isometry3d X_FG;  // geometry pose in its frame
    robot::Shape shape;
  };
  std::vector<std::vector<Geom>> geoms;

  Impl(const robot::RobotModel& r, const grid::WorkspaceGrid& g, BodySelection b)
      : robot(r), grid(g), shapes(r.PlanningShapes(b.robot, b.parts)) {
    for (const auto& frame : shapes) {
      auto& out = geoms.emplace_back();
      for (const robot::Shape& s : frame) {
        Geom gm;
        gm.shape = s;
        const robot::FclShape f = robot::ToFcl(s);
        gm.geom = f.geom;
        gm.X_FG = f.X_FG;
        out.push_back(gm);
      }
    }
  }

  // Exact cube-vs-primitive, with a bounding-sphere prefilter.
  bool Hits(const Geom& g, const Eigen::Isometry3d& X_0F, const fcl::Boxd& cube,
            const fcl::Transform3d& X_cube, const Eigen::Vector3d& c) const {
    const Eigen::Vector3d bc = X_0F * g.shape.BoundingCenter();
    const Eigen::Vector3d excess =
        ((bc - c).cwiseAbs().array() - 0.5 * grid.cell_m).max(0.0).matrix();
    if (excess.norm() > g.shape.BoundingRadius()) return false;
    fcl::CollisionRequestd req;
    fcl::CollisionResultd res;
    const fcl::Transform3d X(X_0F * g.X_FG);
    return fcl::collide(g.geom.get(), X, &cube, X_cube, req, res) > 0;
  }
};

BruteForce::BruteForce(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                       BodySelection bodies)
    : impl_(new Impl(robot, grid, bodies)) {}

BruteForce::~BruteForce() { delete impl_; }

std::vector<uint8_t> BruteForce::Colliding(int64_t cell) const {
  const Impl& m = *impl_;
  const auto& axes = m.robot.axes();
  const int n = static_cast<int>(axes.size());
  std::vector<uint8_t> out(static_cast<size_t>(m.robot.CSpaceCells()), 0);
  const Eigen::Vector3d c = m.grid.Center(cell);
  const fcl::Boxd cube(m.grid.cell_m, m.grid.cell_m, m.grid.cell_m);
  fcl::Transform3d X_cube = fcl::Transform3d::Identity();
  X_cube.translation() = c;
  // Depth-first over the C-cells; a body of frame k that hits at a prefix hits the whole subtree
  // (it does not depend on deeper joints), which is exact, not an approximation.
  std::vector<uint64_t> stride(static_cast<size_t>(n) + 1, 1);
  for (int k = n - 1; k >= 0; --k) stride[k] = stride[k + 1] * static_cast<uint64_t>(axes[k].cells);
  struct Rec {
    const Impl& m;
    const std::vector<robot::CSpaceAxis>& axes;
    const std::vector<uint64_t>& stride;
    const fcl::Boxd& cube;
    const fcl::Transform3d& X_cube;
    const Eigen::Vector3d& c;
    std::vector<uint8_t>& out;
    int n;
    void Go(int frame, const Eigen::Isometry3d& X, uint64_t base) {
      for (const auto& g : m.geoms[static_cast<size_t>(frame)]) {
        if (m.Hits(g, X, cube, X_cube, c)) {
          std::fill(out.begin() + static_cast<int64_t>(base),
                    out.begin() + static_cast<int64_t>(base + stride[static_cast<size_t>(frame)]),
                    1);
          return;
        }
      }
      if (frame == n) return;
      const auto& ax = axes[static_cast<size_t>(frame)];
      const auto& joint = m.robot.joints()[static_cast<size_t>(frame)];
      for (int i = 0; i < ax.cells; ++i) {
        Go(frame + 1, X * joint.Transform(ax.Center(i)),
           base + static_cast<uint64_t>(i) * stride[static_cast<size_t>(frame) + 1]);
      }
    }
  };
  Rec rec{m, axes, stride, cube, X_cube, c, out, n};
  rec.Go(0, Eigen::Isometry3d::Identity(), 0);
  return out;
}

void Compare(const std::vector<Run>& runs, const std::vector<uint8_t>& truth, Accuracy& acc) {
  std::vector<uint8_t> lut(truth.size(), 0);
  for (const Run& r : runs) {
    for (uint32_t i = r.start; i < r.start + r.length; ++i) lut[i] = 1;
  }
  for (size_t i = 0; i < truth.size(); ++i) {
    acc.lut_cells += lut[i];
    acc.true_cells += truth[i];
    if (truth[i] && !lut[i]) ++acc.missing;
    if (lut[i] && !truth[i]) ++acc.false_positive;
  }
}

}  // namespace ilot::lut
