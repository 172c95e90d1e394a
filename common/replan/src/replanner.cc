#include "ilot/replan/replanner.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace ilot::replan {
namespace {

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

absl::StatusOr<Replanner> Replanner::Create(const robot::RobotModel& robot, ReplanOptions options) {
  auto maps = maps::EmptyMaps(robot);
  if (!maps.ok()) return maps.status();
  Replanner r;
  r.options_ = options;
  r.period_ = maps::Periods(robot);
  r.options_.fusion.period = r.period_;
  r.maps_ = *std::move(maps);
  planning::GridPlannerOptions po;
  po.skeleton.delta = options.delta;
  if (options.taut && options.lambda > 0)
    po.shortcut_floor = std::pow(options.collaborative_max / options.lambda, 2);
  r.planner_ = std::make_unique<planning::SkeletonAStar>(po);
  return r;
}

absl::Status Replanner::Update(std::span<const uint8_t> obstacle, std::span<const uint8_t> human) {
  const auto t0 = std::chrono::steady_clock::now();
  auto st = maps::UpdateMaps(obstacle, human, options_.k_h, maps_, options_.threads);
  last_maps_ms_ = Ms(t0);
  return st;
}

double Replanner::ClearanceAt(const Eigen::VectorXd& q) const {
  return maps_.grid.DistanceAt(maps_.grid.CoordsOf(q));
}

ReplanResult Replanner::Replan(const Eigen::VectorXd& current, const Eigen::VectorXd& goal) {
  const auto t0 = std::chrono::steady_clock::now();
  ReplanResult r;
  r.maps_ms = last_maps_ms_;
  const planning::CSpaceGrid& g = maps_.grid;
  const trajectory::DistanceFn dist = [this](const Eigen::VectorXd& q) { return ClearanceAt(q); };
  auto stay = [&](ReplanResult& out) {
    out.path = {current};
    trajectory::Waypoint w{current, Eigen::VectorXd::Zero(current.size()), 0.0};
    out.trajectory.waypoints = {w};
    out.clearance = {ClearanceAt(current)};
    previous_.reset();
    out.total_ms = Ms(t0);
    return out;
  };
  const planning::PlanResult plan =
      planner_->Plan(g, {.start = g.CellAtJoints(current), .goal = g.CellAtJoints(goal)});
  r.plan_ms = plan.plan_time_s * 1e3;
  r.status = plan.status;
  r.reason = std::string(planning::PlanStatusName(plan.status));
  if (!plan.detail.empty()) absl::StrAppend(&r.reason, ": ", plan.detail);
  if (plan.status != planning::PlanStatus::kSuccess) return stay(r);
  trajectory::Path fresh{current};
  for (const Eigen::VectorXd& q : plan.joints) fresh.push_back(q);
  fresh.push_back(goal);
  fresh = maps::Densify(g, fresh, 0.5);
  // Fuse with what is left of the previous path: from its point nearest to the robot on.
  trajectory::Path path = fresh;
  if (previous_ && previous_->size() > 1) {
    size_t k = 0;
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < previous_->size(); ++i) {
      const double d = ((*previous_)[i] - current).norm();
      if (d < best) {
        best = d;
        k = i;
      }
    }
    trajectory::Path rest(previous_->begin() + static_cast<int64_t>(k), previous_->end());
    rest.front() = current;
    auto fused = trajectory::FuseTrajectories(rest, fresh, dist, options_.fusion);
    if (fused.ok()) {
      path = maps::Densify(g, *fused, 0.5);
      r.fused = true;
    }
  }
  const int n = static_cast<int>(current.size());
  const trajectory::JointLimits limits{Eigen::VectorXd::Constant(n, options_.max_velocity),
                                       Eigen::VectorXd::Constant(n, options_.max_acceleration)};
  const trajectory::SpeedParams speed{
      options_.lambda, options_.d_secu,
      std::vector<double>(static_cast<size_t>(n), options_.collaborative_max)};
  auto timed = trajectory::Parametrize(path, dist, limits, speed, period_);
  if (!timed.ok()) {
    r.status = planning::PlanStatus::kInvalidInput;
    r.reason = std::string(timed.status().message());
    return stay(r);
  }
  r.trajectory = *std::move(timed);
  r.path = path;
  for (const auto& w : r.trajectory.waypoints) r.clearance.push_back(ClearanceAt(w.q));
  previous_ = path;
  r.total_ms = Ms(t0) + r.maps_ms;
  return r;
}

}  // namespace ilot::replan
