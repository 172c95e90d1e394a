#include "ilot/scene/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/edt/edt.h"
#include "ilot/lut/lut_file.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/planning/ompl_planners.h"
#include "ilot/skeleton/delta_medial_axis.h"
#include "ilot/util/clock.h"

namespace ilot::scene {
namespace {

// The offline pipeline times its stages on the real clock (it serves ilotctl and benchmarks).
int64_t Now() { return util::RealClock::Instance().MonotonicNs(); }
double MsSince(int64_t t0) { return util::RealClock::Instance().MsSince(t0); }

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  return absl::StrFormat("%.6g", v);
}

}  // namespace

absl::StatusOr<Eigen::VectorXd> PlanningJointsFromUser(const robot::RobotModel& robot,
                                                       const std::vector<double>& values) {
  const auto& axes = robot.axes();
  if (values.size() != axes.size()) {
    return absl::InvalidArgumentError(absl::StrCat(robot.name(), " plans in ", axes.size(),
                                                   " joints, got ", values.size(), " values"));
  }
  Eigen::VectorXd q(static_cast<Eigen::Index>(axes.size()));
  for (size_t i = 0; i < axes.size(); ++i) {
    const robot::Joint& j = robot.joints()[static_cast<size_t>(axes[i].joint)];
    q[static_cast<Eigen::Index>(i)] =
        j.type == robot::JointType::kRevolute ? values[i] * std::numbers::pi / 180.0 : values[i];
  }
  return q;
}

std::string ReportJson(const PlanReport& r, const robot::RobotModel& robot, bool waypoints) {
  std::string j = absl::StrCat("{\"planner\":\"", r.planner,
                               "\",\"found\":", r.found ? "true" : "false", ",\"reason\":\"");
  for (char c : r.reason) {
    if (c == '"' || c == '\\') j += '\\';
    j += c;
  }
  absl::StrAppend(&j, "\",\"length_rad\":", Num(r.length_rad),
                  ",\"min_clearance_cells\":", Num(r.min_clearance_cells),
                  ",\"cum_clearance_cspace\":", Num(r.cum_clearance_cspace),
                  ",\"min_clearance_ws_m\":", Num(r.min_clearance_ws_m),
                  ",\"cum_clearance_ws_m\":", Num(r.cum_clearance_ws_m),
                  ",\"travel_time_s\":", Num(r.travel_time_s), ",\"plan_ms\":", Num(r.plan_ms),
                  ",\"path_cells\":", r.result.cells.size(), ",\"expanded\":", r.result.expanded,
                  ",\"skeleton_evaluations\":", r.result.skeleton_evaluations,
                  ",\"stopped_early\":", r.trajectory.stopped_early ? "true" : "false",
                  ",\"smoothed\":", r.smoothed ? "true" : "false",
                  ",\"taut\":", r.taut ? "true" : "false");
  if (waypoints) {
    std::vector<double> scale;
    for (const robot::CSpaceAxis& a : robot.axes()) {
      scale.push_back(robot.joints()[static_cast<size_t>(a.joint)].type ==
                              robot::JointType::kRevolute
                          ? 180.0 / std::numbers::pi
                          : 1.0);
    }
    absl::StrAppend(&j, ",\"waypoints\":[");
    for (size_t i = 0; i < r.trajectory.waypoints.size(); ++i) {
      const auto& w = r.trajectory.waypoints[i];
      absl::StrAppend(&j, i ? "," : "", "{\"t\":", Num(w.t), ",\"q\":[");
      for (int a = 0; a < w.q.size(); ++a)
        absl::StrAppend(&j, a ? "," : "", Num(w.q[a] * scale[static_cast<size_t>(a)]));
      absl::StrAppend(&j, "],\"qdot\":[");
      for (int a = 0; a < w.qdot.size(); ++a)
        absl::StrAppend(&j, a ? "," : "", Num(w.qdot[a] * scale[static_cast<size_t>(a)]));
      absl::StrAppend(&j, "]}");
    }
    absl::StrAppend(&j, "]");
  }
  absl::StrAppend(&j, "}");
  return j;
}

absl::StatusOr<OfflinePipeline> OfflinePipeline::Create(robot::RobotModel robot,
                                                        std::optional<grid::WorkspaceGrid> grid,
                                                        const std::string& lut_path) {
  OfflinePipeline p;
  p.robot_ = std::make_unique<robot::RobotModel>(std::move(robot));
  if (!lut_path.empty()) {
    auto file = lut::LutFile::Open(lut_path);
    if (!file.ok()) return file.status();
    if (grid && !(*grid == file->grid())) {
      return absl::InvalidArgumentError(
          absl::StrCat(lut_path, ": its workspace grid differs from the one asked for"));
    }
    const auto want = lut::ContentHashHex(*p.robot_, file->grid(), {});
    if (file->content_hash_hex() != want) {
      return absl::FailedPreconditionError(absl::StrCat(
          lut_path, ": built for another robot/parts/grid/body selection (content hash ",
          file->content_hash_hex().substr(0, 12),
          ", this robot with all bodies: ", want.substr(0, 12), ")"));
    }
    auto src = cspace::RunSource::FromFile(*std::move(file));
    if (!src.ok()) return src.status();
    p.source_ = std::make_shared<cspace::RunSource>(*std::move(src));
  } else {
    if (!grid) grid = p.robot_->reference_grid();
    if (!grid)
      return absl::InvalidArgumentError(
          absl::StrCat(p.robot_->name(), " has no reference_grid: give --grid"));
    p.source_ =
        std::make_shared<cspace::RunSource>(cspace::RunSource::FromProjector(*p.robot_, *grid, {}));
  }
  auto proj = cspace::CSpaceProjection::Create(p.source_);
  if (!proj.ok()) return proj.status();
  p.projection_ = std::make_unique<cspace::CSpaceProjection>(*std::move(proj));
  auto maps = maps::EmptyMaps(*p.robot_);
  if (!maps.ok()) return maps.status();
  p.maps_ = *std::move(maps);
  if (static_cast<uint64_t>(p.maps_.grid.topology.Cells()) != p.projection_->CSpaceCells()) {
    return absl::InternalError("LUT C-space size differs from the robot's");
  }
  return p;
}

absl::Status OfflinePipeline::SetScene(Scene scene, double k_h) {
  scene_ = std::move(scene);
  auto t0 = Now();
  labels_ = Voxelize(scene_, grid());
  timing_.voxelize_ms = MsSince(t0);
  t0 = Now();
  if (auto st = projection_->Rebuild(OccupiedCells(labels_)); !st.ok()) return st;
  projection_->Publish();
  timing_.project_ms = MsSince(t0);
  t0 = Now();
  if (auto st = maps::UpdateMaps(projection_->obstacle(), projection_->human(),
                                 static_cast<float>(k_h), maps_);
      !st.ok()) {
    return st;
  }
  timing_.maps_ms = MsSince(t0);
  clearance_ = std::make_unique<WorkspaceClearance>(*robot_, scene_);
  return absl::OkStatus();
}

planning::Planner& OfflinePipeline::PlannerFor(const PlanOptions& o) {
  const double floor = o.taut && o.lambda > 0 ? std::pow(o.collaborative_max / o.lambda, 2) : 0.0;
  const std::string key = absl::StrCat(o.planner, "/", o.delta, "/", o.sampling_time_s, "/", o.seed,
                                       "/", o.simplify, "/", floor);
  auto& slot = planners_[key];
  if (!slot) {
    const planning::GridPlannerOptions g{.skeleton = {.delta = o.delta}, .shortcut_floor = floor};
    if (o.planner == "skeleton") {
      slot = std::make_unique<planning::SkeletonAStar>(g);
    } else if (o.planner == "astar-inflated") {
      slot = std::make_unique<planning::InflatedAStar>(g);
    } else {
      slot = std::make_unique<planning::OmplPlanner>(planning::OmplPlannerOptions{
          .algorithm = o.planner == "prm" ? planning::OmplAlgorithm::kPrm
                                          : planning::OmplAlgorithm::kRrtConnect,
          .time_limit_s = o.sampling_time_s,
          .seed = o.seed,
          .simplify = o.simplify,
          // Drivable paths only: the speed modulation does not move where D < d_secu.
          .min_clearance = std::nextafter(o.d_secu, 0.0)});
    }
  }
  return *slot;
}

OfflinePipeline::Driven OfflinePipeline::Drive(const Eigen::VectorXd& start,
                                               const std::vector<Eigen::VectorXd>& states,
                                               const Eigen::VectorXd& goal,
                                               const PlanOptions& o) const {
  const planning::CSpaceGrid& g = maps_.grid;
  const int rank = g.topology.Rank();
  Driven out;
  // The path actually driven: exact start, the planner's states, exact goal.
  trajectory::Path raw;
  raw.push_back(start);
  for (const Eigen::VectorXd& q : states) raw.push_back(q);
  raw.push_back(goal);
  const std::vector<double> period = maps::Periods(*robot_);
  const trajectory::DistanceFn dist = [&g](const Eigen::VectorXd& q) {
    return g.DistanceAt(g.CoordsOf(q));
  };
  out.path = maps::Densify(g, raw, 0.5);
  if (o.smooth_cells > 0) {
    // Control points every k cells of the densified path, then a cubic B-spline, kept only if
    // it (samples and densified chords) never comes closer than d_secu. The smoothest spline that
    // stays clear wins, k = 4, 2, 1 times smooth_cells: the same rule for every planner, so a path
    // with more clearance gets a smoother, faster spline.
    const trajectory::Path densified = out.path;
    for (const double factor : {4.0, 2.0, 1.0}) {
      trajectory::Path control;
      const size_t every =
          std::max<size_t>(1, static_cast<size_t>(std::lround(2 * o.smooth_cells * factor)));
      for (size_t i = 0; i < densified.size(); i += every) control.push_back(densified[i]);
      if (control.size() < 2 || (control.back() - densified.back()).norm() > 0)
        control.push_back(densified.back());
      const trajectory::SmoothedPath sm =
          trajectory::SmoothBSpline(control, 8, dist, o.d_secu, period);
      if (!sm.smoothed) continue;
      const trajectory::Path dense = maps::Densify(g, sm.path, 0.25);
      bool clear = true;
      for (const Eigen::VectorXd& q : dense) clear = clear && dist(q) >= o.d_secu;
      if (!clear) continue;
      out.path = maps::Densify(g, sm.path, 0.5);
      out.smoothed = true;
      break;
    }
  }
  trajectory::JointLimits limits{
      .max_velocity = Eigen::VectorXd::Constant(rank, o.max_velocity),
      .max_acceleration = Eigen::VectorXd::Constant(rank, o.max_acceleration)};
  const trajectory::SpeedParams speed{
      .lambda = o.lambda,
      .d_secu = o.d_secu,
      .collaborative_max = std::vector<double>(static_cast<size_t>(rank), o.collaborative_max)};
  auto timed = trajectory::Parametrize(out.path, dist, limits, speed, period);
  if (!timed.ok()) {
    out.status = timed.status();
    return out;
  }
  out.trajectory = *std::move(timed);
  out.travel_time_s = out.trajectory.waypoints.empty() ? 0.0 : out.trajectory.waypoints.back().t;
  return out;
}

bool OfflinePipeline::Faster(const Driven& a, const Driven& b) {
  if (a.trajectory.stopped_early != b.trajectory.stopped_early) return !a.trajectory.stopped_early;
  return a.travel_time_s < b.travel_time_s;
}

absl::StatusOr<PlanReport> OfflinePipeline::Plan(const Eigen::VectorXd& start,
                                                 const Eigen::VectorXd& goal,
                                                 const PlanOptions& o) {
  if (o.planner != "skeleton" && o.planner != "astar-inflated" && o.planner != "rrtconnect" &&
      o.planner != "prm") {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown planner '", o.planner, "' (skeleton, astar-inflated, rrtconnect, prm)"));
  }
  const planning::CSpaceGrid& g = maps_.grid;
  const int rank = g.topology.Rank();
  if (start.size() != rank || goal.size() != rank) {
    return absl::InvalidArgumentError(absl::StrCat("start/goal need ", rank, " joint values"));
  }
  PlanReport r;
  r.planner = o.planner;
  const planning::PlanRequest req{.start = g.CellAtJoints(start), .goal = g.CellAtJoints(goal)};
  r.result = PlannerFor(o).Plan(g, req);
  r.plan_ms = r.result.plan_time_s * 1e3;
  r.found = r.result.status == planning::PlanStatus::kSuccess;
  r.reason = std::string(planning::PlanStatusName(r.result.status));
  if (!r.found) {
    if (!r.result.detail.empty()) absl::StrAppend(&r.reason, ": ", r.result.detail);
    return r;
  }
  const std::vector<double> period = maps::Periods(*robot_);
  Driven driven = Drive(start, r.result.joints, goal, o);
  if (!driven.status.ok()) return driven.status;
  if (!r.result.raw_joints.empty()) {
    // The pulled-taut path is kept only if its final trajectory (smoothed and timed) is no
    // slower than the raw skeleton path's: the shortcut's time model ignores the smoothing and
    // the acceleration limits.
    Driven raw = Drive(start, r.result.raw_joints, goal, o);
    if (!raw.status.ok()) return raw.status;
    if (Faster(raw, driven)) {
      driven = std::move(raw);
      r.taut = false;
      r.result.joints = std::move(r.result.raw_joints);
      r.result.cells.clear();
      for (const Eigen::VectorXd& q : r.result.joints) r.result.cells.push_back(g.CellAtJoints(q));
      planning::FinishGridPath(g, r.result);
    } else {
      r.taut = true;
    }
    r.result.raw_joints.clear();
  }
  r.path = std::move(driven.path);
  r.smoothed = driven.smoothed;
  r.trajectory = std::move(driven.trajectory);
  r.travel_time_s = driven.travel_time_s;
  std::vector<planning::CellPoint> cells;
  for (const Eigen::VectorXd& q : r.path) cells.push_back(g.CoordsOf(q));
  const planning::PathMetrics pm = planning::EvaluatePath(g, cells);
  r.min_clearance_cells = pm.min_clearance;
  r.cum_clearance_cspace = pm.cumulative_clearance;
  for (size_t i = 1; i < r.path.size(); ++i)
    r.length_rad += trajectory::Diff(r.path[i - 1], r.path[i], period).norm();
  if (r.trajectory.stopped_early) {
    // The speed modulation stops before the first point below d_secu: the goal is not reached.
    r.found = false;
    r.reason = absl::StrCat("STOPPED_EARLY: the path comes closer than d_secu = ", o.d_secu,
                            " C-cells to an obstacle; the robot stops there after ",
                            r.travel_time_s, " s");
  }
  if (o.workspace_clearance && clearance_) {
    const PathClearance pc = clearance_->Along(r.path, period);
    r.min_clearance_ws_m = pc.min_m;
    r.cum_clearance_ws_m = pc.cumulative_m;
  }
  return r;
}

absl::StatusOr<std::vector<uint8_t>> OfflinePipeline::Skeleton(double delta) const {
  auto dma = skeleton::DeltaMedialAxis::Create(maps_.grid.topology, maps_.grid.distance,
                                               maps_.grid.nearest, {.delta = delta});
  if (!dma.ok()) return dma.status();
  return dma->ComputeAll();
}

}  // namespace ilot::scene
