#include "ilot/planning/exact_check.h"

#include <fcl/fcl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/robot/fcl_geometry.h"
#include "ilot/robot/inverse_kinematics.h"

namespace ilot::planning {
namespace {

struct Geom {
  std::shared_ptr<fcl::CollisionGeometryd> geom;
  fcl::Transform3d X = fcl::Transform3d::Identity();  ///< FCL geometry in frame 0
  Eigen::Vector3d center = Eigen::Vector3d::Zero();   ///< bounding sphere, frame 0
  double bound = 0;
};

Geom MakeGeom(const robot::Shape& s) {
  Geom g;
  const robot::FclShape f = robot::ToFcl(s);
  g.geom = f.geom;
  g.X = fcl::Transform3d(f.X_FG);
  g.center = s.BoundingCenter();
  g.bound = s.BoundingRadius();
  return g;
}

/// Largest |translation| of joint j's transform over its range.
double JointReach(const robot::Joint& j) {
  if (j.type == robot::JointType::kPrismatic) {
    const double d = std::max(std::abs(j.d + j.min), std::abs(j.d + j.max));
    return std::hypot(d, j.r);
  }
  return std::hypot(j.d, j.r);
}

}  // namespace

struct ExactChecker::Impl {
  const robot::RobotModel* robot = nullptr;
  ExactCheckOptions options;
  Eigen::Isometry3d X_0W = Eigen::Isometry3d::Identity();
  std::vector<Geom> cells, statics;
  // The cells' boxes by bucket (kBucketCells^3 grid cells; a box never leaves its bucket), so a
  // query visits only the buckets within reach of a body.
  Eigen::Vector3d bucket_origin = Eigen::Vector3d::Zero();
  double bucket_m = 1.0;
  std::array<int, 3> buckets{0, 0, 0};
  std::vector<std::vector<uint32_t>> bucket_items;
  std::vector<robot::Shape> static_shapes;
  std::vector<double> lipschitz;  // per joint (all joints)

  std::vector<double> wrist;  // full joint vector whose non-planning values are used

  std::vector<double> Full(const Eigen::VectorXd& q) const {
    const std::vector<double> v(q.data(), q.data() + q.size());
    if (static_cast<size_t>(q.size()) == robot->joints().size()) return v;
    std::vector<double> out = wrist;
    for (size_t i = 0; i < v.size() && i < out.size(); ++i) out[i] = v[i];
    return out;
  }

  double ClearanceFull(const std::vector<double>& q) const {
    double best = std::numeric_limits<double>::infinity();
    if (cells.empty() && statics.empty()) return best;
    // With cells, clearances are reported up to kSearchCapM: nothing farther needs measuring.
    if (!cells.empty()) best = kSearchCapM;
    const std::vector<Eigen::Isometry3d> X = robot->Forward(q);
    for (const robot::Body& b : robot->bodies()) {
      if (b.envelope || b.frame == 0) continue;
      for (const robot::Shape& shape : b.shapes) {
        const robot::Shape shape_0 = shape.Transformed(X_0W * X[static_cast<size_t>(b.frame)]);
        const Geom body = MakeGeom(shape_0);
        auto visit = [&](const Geom& o) {
          // Lower bounds first (bounding spheres, then the body's exact distance to the
          // obstacle's bounding centre); FCL's GJK only for what may come nearer than best.
          if ((body.center - o.center).norm() - body.bound - o.bound >= best) return;
          if (robot::DistanceToPoint(shape_0, o.center) - o.bound >= best) return;
          fcl::DistanceRequestd req;
          fcl::DistanceResultd res;
          const double d = fcl::distance(body.geom.get(), body.X, o.geom.get(), o.X, req, res);
          best = std::min(best, std::max(0.0, d));
        };
        for (const Geom& o : statics) visit(o);
        if (best <= 0.0) return 0.0;
        if (cells.empty()) continue;
        // Boxes in buckets outside the cube of half-side `reach` about the body's bounding
        // centre are farther than min(best, kSearchCapM) from the body: they cannot lower a
        // clearance that is reported up to kSearchCapM.
        const double reach = body.bound + std::min(best, kSearchCapM);
        std::array<int, 3> lo{}, hi{};
        bool any = true;
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::max(
              0,
              static_cast<int>(std::floor((body.center[a] - reach - bucket_origin[a]) / bucket_m)));
          hi[a] = std::min(
              buckets[a] - 1,
              static_cast<int>(std::floor((body.center[a] + reach - bucket_origin[a]) / bucket_m)));
          any = any && lo[a] <= hi[a];
        }
        if (!any) continue;
        for (int z = lo[2]; z <= hi[2]; ++z) {
          for (int y = lo[1]; y <= hi[1]; ++y) {
            for (int x = lo[0]; x <= hi[0]; ++x) {
              const size_t k = static_cast<size_t>(x + buckets[0] * (y + buckets[1] * z));
              for (uint32_t i : bucket_items[k]) visit(cells[i]);
            }
          }
        }
        if (best <= 0.0) return 0.0;
      }
    }
    return best;
  }
};

ExactChecker::ExactChecker(const robot::RobotModel& robot, ExactCheckOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.robot = &robot;
  m.options = options;
  if (!(m.options.sample_m > 0.0)) m.options.sample_m = ExactCheckOptions{}.sample_m;
  if (!(m.options.cartesian_step_m > 0.0))
    m.options.cartesian_step_m = ExactCheckOptions{}.cartesian_step_m;
  m.X_0W = robot.X_W0().inverse();
  m.wrist = robot.FullConfig({});
  // R_k: joint k (between frames k and k+1) moves the bodies of frames >= k+1. A point of such
  // a body in frame f is at most sum_{j=k}^{f-1} reach(j) + (its shape's bounding radius about
  // the frame-f origin) from the origin of frame k, which lies on joint k's axis.
  const auto& joints = robot.joints();
  const size_t n = joints.size();
  std::vector<double> body_radius(n + 1, -1.0);  // per frame, -1 = no body
  for (const robot::Body& b : robot.bodies()) {
    if (b.envelope) continue;
    for (const robot::Shape& s : b.shapes) {
      body_radius[static_cast<size_t>(b.frame)] =
          std::max(body_radius[static_cast<size_t>(b.frame)], s.BoundingRadiusAboutOrigin());
    }
  }
  m.lipschitz.assign(n, 0.0);
  for (size_t k = 0; k < n; ++k) {
    if (joints[k].type == robot::JointType::kPrismatic) {
      m.lipschitz[k] = 1.0;  // a pure translation of everything it carries
      continue;
    }
    double chain = 0.0, r = 0.0;
    for (size_t f = k + 1; f <= n; ++f) {
      chain += JointReach(joints[f - 1]);
      if (body_radius[f] >= 0) r = std::max(r, chain + body_radius[f]);
    }
    m.lipschitz[k] = r;
  }
}

ExactChecker::~ExactChecker() = default;
ExactChecker::ExactChecker(ExactChecker&&) noexcept = default;
ExactChecker& ExactChecker::operator=(ExactChecker&&) noexcept = default;

absl::Status ExactChecker::SetCells(const grid::WorkspaceGrid& grid,
                                    std::span<const uint8_t> labels, bool skip_explained) {
  if (static_cast<int64_t>(labels.size()) != grid.Cells()) {
    return absl::InvalidArgumentError(
        absl::StrCat("labels: ", labels.size(), " cells, the grid has ", grid.Cells()));
  }
  std::vector<Geom> out;
  constexpr int kB = kBucketCells;
  Impl& m = *impl_;
  m.bucket_origin = grid.origin_0;
  m.bucket_m = kB * grid.cell_m;
  for (int a = 0; a < 3; ++a) m.buckets[static_cast<size_t>(a)] = (grid.dims[a] + kB - 1) / kB;
  m.bucket_items.assign(static_cast<size_t>(m.buckets[0]) * m.buckets[1] * m.buckets[2], {});
  const double explain_r = 0.5 * std::sqrt(3.0) * grid.cell_m;
  const auto occupied_cell = [&](int64_t c) {
    const uint8_t l = labels[static_cast<size_t>(c)];
    if (l == 2) return true;
    if (l != 1) return false;
    if (!skip_explained) return true;
    const Eigen::Vector3d p = grid.Center(c);
    for (const robot::Shape& s : impl_->static_shapes) {
      if (robot::DistanceToPoint(s, p) <= explain_r) return false;
    }
    return true;
  };
  const int nx = grid.dims[0];
  for (int k = 0; k < grid.dims[2]; ++k) {
    for (int j = 0; j < grid.dims[1]; ++j) {
      const int64_t row = grid.Flat(0, j, k);
      for (int i = 0; i < nx;) {
        if (!occupied_cell(row + i)) {
          ++i;
          continue;
        }
        int e = i;
        while (e < nx && e / kB == i / kB && occupied_cell(row + e)) ++e;
        // Cells i .. e-1 of this row (within one bucket): one box.
        const Eigen::Vector3d lo = grid.origin_0 + grid.cell_m * Eigen::Vector3d(i, j, k);
        const Eigen::Vector3d hi = grid.origin_0 + grid.cell_m * Eigen::Vector3d(e, j + 1, k + 1);
        m.bucket_items[static_cast<size_t>(i / kB +
                                           m.buckets[0] * (j / kB + m.buckets[1] * (k / kB)))]
            .push_back(static_cast<uint32_t>(out.size()));
        out.push_back(MakeGeom(robot::Shape::Box(0.5 * (lo + hi), 0.5 * (hi - lo))));
        i = e;
      }
    }
  }
  m.cells = std::move(out);
  return absl::OkStatus();
}

absl::Status ExactChecker::SetWrist(std::span<const double> full_q) {
  if (full_q.size() != impl_->robot->joints().size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "wrist: ", full_q.size(), " joint values, the robot has ", impl_->robot->joints().size()));
  }
  for (const double v : full_q) {
    if (!std::isfinite(v)) return absl::InvalidArgumentError("wrist: joint values must be finite");
  }
  impl_->wrist.assign(full_q.begin(), full_q.end());
  return absl::OkStatus();
}

void ExactChecker::SetStatic(std::vector<robot::Shape> shapes_0) {
  impl_->statics.clear();
  impl_->static_shapes = shapes_0;
  for (const robot::Shape& s : shapes_0) impl_->statics.push_back(MakeGeom(s));
}

size_t ExactChecker::obstacle_count() const { return impl_->cells.size() + impl_->statics.size(); }

double ExactChecker::Clearance(const Eigen::VectorXd& q) const {
  return impl_->ClearanceFull(impl_->Full(q));
}

const std::vector<double>& ExactChecker::lipschitz() const { return impl_->lipschitz; }
const ExactCheckOptions& ExactChecker::options() const { return impl_->options; }
const robot::RobotModel& ExactChecker::robot() const { return *impl_->robot; }

double ExactChecker::MotionBound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  const std::vector<double> fa = impl_->Full(a), fb = impl_->Full(b);
  double bound = 0.0;
  for (size_t k = 0; k < fa.size() && k < fb.size(); ++k)
    bound += impl_->lipschitz[k] * std::abs(fb[k] - fa[k]);
  return bound;
}

SegmentCheck ExactChecker::CheckJointSegment(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                             double margin_m) const {
  SegmentCheck out;
  out.joints = {a, b};
  if (a.size() != b.size()) {
    out.detail = "segment ends have different sizes";
    return out;
  }
  const Impl& m = *impl_;
  const std::vector<double> fa = m.Full(a), fb = m.Full(b);
  const double bound = MotionBound(a, b);
  const int n = std::max(1, static_cast<int>(std::ceil(bound / m.options.sample_m)));
  // Samples 0..n: between neighbours no body point moves more than bound / n <= sample_m.
  const double half_gap = 0.5 * bound / n;
  double min_c = std::numeric_limits<double>::infinity();
  std::vector<double> q(fa.size());
  for (int s = 0; s <= n; ++s) {
    const double t = static_cast<double>(s) / n;
    for (size_t k = 0; k < q.size(); ++k) q[k] = fa[k] + t * (fb[k] - fa[k]);
    min_c = std::min(min_c, m.ClearanceFull(q));
    ++out.samples;
    if (min_c - half_gap < margin_m) {
      out.min_clearance_m = std::max(0.0, min_c - half_gap);
      out.detail = absl::StrFormat("clearance %.4f m < margin %.4f m at t = %.3f",
                                   out.min_clearance_m, margin_m, t);
      return out;
    }
  }
  out.min_clearance_m = std::isinf(min_c) ? min_c : std::max(0.0, min_c - half_gap);
  out.ok = true;
  return out;
}

SegmentCheck ExactChecker::CheckCartesianSegment(const Eigen::VectorXd& start,
                                                 const Eigen::Vector3d& displacement_0,
                                                 double margin_m) const {
  SegmentCheck out;
  const Impl& m = *impl_;
  const robot::RobotModel& robot = *m.robot;
  const int dofs = robot.planning_dofs();
  if (start.size() < dofs || !displacement_0.allFinite()) {
    out.detail = "bad Cartesian segment input";
    return out;
  }
  // The wrist (non-planning joints) keeps start's values along the line.
  const std::vector<double> full = m.Full(start);
  auto to_full = [&](const std::vector<double>& qp) {
    Eigen::VectorXd v(static_cast<Eigen::Index>(full.size()));
    for (size_t k = 0; k < full.size(); ++k) v[static_cast<Eigen::Index>(k)] = full[k];
    for (int k = 0; k < dofs; ++k) v[k] = qp[static_cast<size_t>(k)];
    return v;
  };
  std::vector<double> prev(full.begin(), full.begin() + dofs);
  const Eigen::Vector3d p0 = robot::ToolPoint(robot, prev);
  const double len = displacement_0.norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(len / m.options.cartesian_step_m)));
  Eigen::VectorXd prev_full = to_full(prev);
  out.joints.push_back(prev_full.head(dofs));
  out.min_clearance_m = std::numeric_limits<double>::infinity();
  for (int s = 1; s <= steps; ++s) {
    const Eigen::Vector3d target = p0 + displacement_0 * (static_cast<double>(s) / steps);
    robot::IkOptions io;
    io.restarts = 1;  // the seed only: a straight line follows one IK branch
    auto q = robot::SolvePositionIk(robot, target, prev, io);
    if (!q.ok()) {
      out.detail =
          absl::StrCat("IK cannot follow the line at ", s, "/", steps, ": ", q.status().message());
      out.min_clearance_m = 0.0;
      return out;
    }
    double jump = 0.0;
    for (int k = 0; k < dofs; ++k)
      jump = std::max(jump, std::abs((*q)[static_cast<size_t>(k)] - prev[static_cast<size_t>(k)]));
    if (jump > m.options.max_ik_jump_rad) {
      out.detail = absl::StrFormat("IK jumps %.3f rad at %d/%d (a singularity or a branch change)",
                                   jump, s, steps);
      out.min_clearance_m = 0.0;
      return out;
    }
    const Eigen::VectorXd next_full = to_full(*q);
    const SegmentCheck piece = CheckJointSegment(prev_full, next_full, margin_m);
    out.samples += piece.samples;
    out.min_clearance_m = std::min(out.min_clearance_m, piece.min_clearance_m);
    if (!piece.ok) {
      out.detail = absl::StrCat("at ", s, "/", steps, " of the line: ", piece.detail);
      return out;
    }
    out.joints.push_back(next_full.head(dofs));
    prev = *q;
    prev_full = next_full;
  }
  out.ok = true;
  return out;
}

}  // namespace ilot::planning
