#include "ilot/replan/replanner.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace ilot::replan {
namespace {

/// A C-obstacle cell, or one no planner starts from / ends in (D <= 0).
bool Blocked(const planning::CSpaceGrid& g, int64_t cell) {
  return cell >= 0 && (g.occupancy[static_cast<size_t>(cell)] != 0 ||
                       !(g.distance[static_cast<size_t>(cell)] > 0.0F));
}

}  // namespace

absl::StatusOr<Replanner> Replanner::Create(const robot::RobotModel& robot, ReplanOptions options,
                                            const util::Clock& clock) {
  auto maps = maps::EmptyMaps(robot);
  if (!maps.ok()) return maps.status();
  Replanner r;
  r.clock_ = &clock;
  r.options_ = options;
  r.period_ = maps::Periods(robot);
  for (const auto& axis : robot.axes()) r.period_step_.push_back(axis.step);
  r.options_.fusion.period = r.period_;
  r.maps_ = *std::move(maps);
  planning::GridPlannerOptions po;
  po.skeleton.delta = options.delta;
  if (options.taut && options.lambda > 0)
    po.shortcut_floor = std::pow(options.collaborative_max / options.lambda, 2);
  r.planner_ = std::make_unique<planning::SkeletonAStar>(po);
  if (options.fallback_delta > 0) {
    planning::GridPlannerOptions fo;
    fo.skeleton.delta = options.fallback_delta;
    r.fallback_ = std::make_unique<planning::InflatedAStar>(fo);
  }
  return r;
}

absl::Status Replanner::Update(std::span<const uint8_t> obstacle, std::span<const uint8_t> human) {
  const int64_t t0 = clock_->MonotonicNs();
  auto st = maps::UpdateMaps(obstacle, human, options_.k_h, maps_, options_.threads);
  last_maps_ms_ = clock_->MsSince(t0);
  return st;
}

double Replanner::ClearanceAt(const Eigen::VectorXd& q) const {
  return maps_.grid.DistanceAt(maps_.grid.CoordsOf(q));
}

bool Replanner::EndsBlocked(const Eigen::VectorXd& current, const Eigen::VectorXd& goal) const {
  const planning::CSpaceGrid& g = maps_.grid;
  return Blocked(g, g.CellAtJoints(current)) || Blocked(g, g.CellAtJoints(goal));
}

ReplanResult Replanner::Replan(const Eigen::VectorXd& current, const Eigen::VectorXd& goal,
                               const planning::StopCondition& stop,
                               const planning::ExactChecker* exact) {
  const int64_t t0 = clock_->MonotonicNs();
  ReplanResult r;
  r.maps_ms = last_maps_ms_;
  const planning::CSpaceGrid& g = maps_.grid;
  // Connected plans: the C-cells of their exact-checked connecting segments are driven at the
  // clearance floor (ReplanOptions::near); every other point at its own clearance.
  std::vector<int64_t> connect_cells;
  const double connect_floor = std::max(
      options_.d_secu,
      std::pow(options_.near.connect_speed_scale * options_.collaborative_max / options_.lambda,
               2));
  const trajectory::DistanceFn dist = [&](const Eigen::VectorXd& q) {
    const double d = ClearanceAt(q);
    if (connect_cells.empty() || d >= connect_floor) return d;
    const int64_t c = g.CellAtJoints(q);
    return std::find(connect_cells.begin(), connect_cells.end(), c) != connect_cells.end()
               ? connect_floor
               : d;
  };
  auto stay = [&](ReplanResult& out) {
    out.path = {current};
    trajectory::Waypoint w{current, Eigen::VectorXd::Zero(current.size()), 0.0};
    out.trajectory.waypoints = {w};
    out.clearance = {ClearanceAt(current)};
    if (out.status != planning::PlanStatus::kStopped) previous_.reset();
    out.total_ms = clock_->MsSince(t0);
    return out;
  };
  // An end in a C-obstacle cell whose exact configuration is clear: exact-checked connections.
  std::optional<planning::NearPlan> exact_plan;
  std::string near_refusal;
  if (exact != nullptr && EndsBlocked(current, goal)) {
    // The last stretch: a goal within direct_goal_cells is driven to straight from where the
    // robot is when that segment passes the exact check. (The connection PlanNear would make
    // starts at a cell centre; from the robot's cell, going back there first at every replan
    // would hold the robot short of the goal.)
    bool near_goal = true;
    for (int a = 0; a < current.size() && near_goal; ++a) {
      near_goal = std::abs(goal[a] - current[a]) <=
                  options_.direct_goal_cells * period_step_[static_cast<size_t>(a)];
    }
    if (near_goal) {
      const int64_t t_direct = clock_->MonotonicNs();
      planning::SegmentCheck direct =
          exact->CheckJointSegment(current, goal, options_.near.connect_margin_m);
      r.plan_ms += clock_->MsSince(t_direct);
      if (direct.ok && exact->Clearance(goal) >= options_.near.margin_m) {
        exact_plan.emplace();
        exact_plan->status = planning::PlanStatus::kSuccess;
        exact_plan->goal_connected = true;
        exact_plan->goal_clearance_m = direct.min_clearance_m;
        exact_plan->segments.push_back({.kind = planning::SegmentKind::kConnectGoal,
                                        .joints = {current, goal},
                                        .min_clearance_m = direct.min_clearance_m,
                                        .speed_scale = options_.near.connect_speed_scale});
      }
    }
  }
  if (exact != nullptr && !exact_plan && EndsBlocked(current, goal)) {
    exact_plan =
        planning::PlanNear(*planner_, g, *exact, current, goal, options_.near, stop, *clock_);
    r.plan_ms += exact_plan->plan_time_s * 1e3;
    if (exact_plan->status == planning::PlanStatus::kGoalUnreachable && fallback_) {
      // As below: the connected cells in a pocket thinner than delta, A* over D > fallback_delta.
      exact_plan =
          planning::PlanNear(*fallback_, g, *exact, current, goal, options_.near, stop, *clock_);
      r.plan_ms += exact_plan->plan_time_s * 1e3;
    }
    if (exact_plan->status == planning::PlanStatus::kStopped) {
      r.status = exact_plan->status;
      r.reason = "STOPPED";
      return stay(r);
    }
    if (exact_plan->status != planning::PlanStatus::kSuccess) {
      near_refusal = absl::StrCat(
          " (exact connection: ", std::string(planning::PlanStatusName(exact_plan->status)), ": ",
          exact_plan->detail, ")");
      exact_plan.reset();
    }
  }
  // A goal whose C-cell is a C-obstacle (often only for now: a cell the arm itself hides from
  // every camera) is approached: the plan ends at the nearest clear C-cell within
  // options_.goal_detour_cells, and the status stays kGoalInCollision.
  const int64_t asked_cell = g.CellAtJoints(goal);
  int64_t goal_cell = asked_cell;
  Eigen::VectorXd target = goal;
  bool detour = false;
  if (!exact_plan && options_.goal_detour_cells > 0 && Blocked(g, goal_cell)) {
    const int64_t near = maps::NearestClearCell(g, goal_cell, 0.0);
    if (near >= 0 && g.topology.Distance(near, goal_cell) <= options_.goal_detour_cells) {
      detour = true;
      target = g.JointsOfCell(near);
      goal_cell = near;
    }
  }
  const planning::PlanRequest request{
      .start = g.CellAtJoints(current), .goal = goal_cell, .stop = stop};
  planning::PlanResult plan;
  if (exact_plan) {
    plan.status = planning::PlanStatus::kSuccess;
    plan.joints = exact_plan->Joints();
    r.start_connected = exact_plan->start_connected;
    r.goal_connected = exact_plan->goal_connected;
  } else {
    plan = planner_->Plan(g, request);
    r.plan_ms += plan.plan_time_s * 1e3;
  }
  r.status = plan.status;
  r.reason = std::string(planning::PlanStatusName(plan.status));
  if (!plan.detail.empty()) absl::StrAppend(&r.reason, ": ", plan.detail);
  if (exact_plan) {
    absl::StrAppendFormat(
        &r.reason, ": %s%s joined by exact-checked segments (clear by %.3f m)",
        r.start_connected ? "start" : "",
        r.start_connected && r.goal_connected ? " and goal"
        : r.goal_connected                    ? "goal"
                                              : "",
        r.start_connected ? exact_plan->start_clearance_m : exact_plan->goal_clearance_m);
  }
  if (!exact_plan && plan.status == planning::PlanStatus::kGoalUnreachable && fallback_) {
    // The skeleton does not reach (an end in a pocket thinner than delta): A* over the free
    // cells with D > fallback_delta; the speed modulation slows the robot there.
    planning::PlanResult near = fallback_->Plan(g, request);
    r.plan_ms += near.plan_time_s * 1e3;
    if (near.status == planning::PlanStatus::kSuccess) {
      r.status = near.status;
      r.reason = absl::StrFormat("SUCCESS: by A* over cells with D > %g (the skeleton: %s)",
                                 options_.fallback_delta, r.reason);
      plan = std::move(near);
    }
  }
  if (plan.status != planning::PlanStatus::kSuccess) {
    r.reason += near_refusal;
    return stay(r);
  }
  if (detour) {
    r.status = planning::PlanStatus::kGoalInCollision;
    r.reason = absl::StrFormat(
        "GOAL_IN_COLLISION: the goal's C-cell is a C-obstacle; approaching the nearest clear "
        "C-cell, %.2f C-cells from it%s",
        g.topology.Distance(goal_cell, asked_cell), near_refusal);
  }
  const int n = static_cast<int>(current.size());
  const trajectory::JointLimits limits{Eigen::VectorXd::Constant(n, options_.max_velocity),
                                       Eigen::VectorXd::Constant(n, options_.max_acceleration)};
  const trajectory::SpeedParams speed{
      options_.lambda, options_.d_secu,
      std::vector<double>(static_cast<size_t>(n), options_.collaborative_max)};
  // The remainder of the previous path, from its point nearest to the robot on.
  trajectory::Path rest;
  if (exact_plan) {
    for (const planning::NearSegment& seg : exact_plan->segments) {
      if (seg.kind != planning::SegmentKind::kConnectStart &&
          seg.kind != planning::SegmentKind::kConnectGoal)
        continue;
      for (const Eigen::VectorXd& q : maps::Densify(g, seg.joints, 0.1))
        connect_cells.push_back(g.CellAtJoints(q));
    }
  } else if (previous_ && previous_->size() > 1) {
    size_t k = 0;
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < previous_->size(); ++i) {
      const double d = ((*previous_)[i] - current).norm();
      if (d < best) {
        best = d;
        k = i;
      }
    }
    rest.assign(previous_->begin() + static_cast<int64_t>(k), previous_->end());
    rest.front() = current;
  }
  struct Driven {
    trajectory::Path path;
    absl::StatusOr<trajectory::TimedTrajectory> timed;
    bool fused = false;
  };
  // A planner path, densified, fused with the remainder and timed.
  auto drive = [&](const std::vector<Eigen::VectorXd>& states) {
    trajectory::Path fresh{current};
    // The plan starts at the centre of the robot's C-cell: going back there first would turn a
    // robot already on its way round at every replan (at sensor rate it would never leave the
    // cell). It goes on to the next cell instead; the segment stays in the two cells.
    const size_t skip = states.size() >= 2 && g.CellAtJoints(states[0]) == g.CellAtJoints(current);
    for (size_t i = skip; i < states.size(); ++i) fresh.push_back(states[i]);
    if (!fresh.back().isApprox(target, 0.0)) fresh.push_back(target);
    fresh = maps::Densify(g, fresh, 0.5);
    Driven d{.path = fresh, .timed = absl::UnknownError("not timed"), .fused = false};
    if (!rest.empty()) {
      auto fused = trajectory::FuseTrajectories(rest, fresh, dist, options_.fusion);
      if (fused.ok()) {
        d.path = maps::Densify(g, *fused, 0.5);
        d.fused = true;
      }
    }
    d.timed = trajectory::Parametrize(d.path, dist, limits, speed, period_);
    return d;
  };
  Driven chosen = drive(plan.joints);
  if (chosen.timed.ok() && !plan.raw_joints.empty()) {
    // Pulled taut only where that costs no speed, on the final trajectory: the raw skeleton
    // path is driven the same way and kept if it reaches the goal sooner.
    Driven raw = drive(plan.raw_joints);
    auto reaches = [](const trajectory::TimedTrajectory& t) { return !t.stopped_early; };
    if (raw.timed.ok() &&
        (reaches(*raw.timed) != reaches(*chosen.timed)
             ? reaches(*raw.timed)
             : raw.timed->waypoints.back().t < chosen.timed->waypoints.back().t)) {
      chosen = std::move(raw);
    }
  }
  auto& timed = chosen.timed;
  const trajectory::Path& path = chosen.path;
  r.fused = chosen.fused;
  if (!timed.ok()) {
    r.status = planning::PlanStatus::kInvalidInput;
    r.reason = std::string(timed.status().message());
    return stay(r);
  }
  r.trajectory = *std::move(timed);
  r.path = path;
  for (const auto& w : r.trajectory.waypoints) r.clearance.push_back(ClearanceAt(w.q));
  previous_ = path;
  r.total_ms = clock_->MsSince(t0) + r.maps_ms;
  return r;
}

}  // namespace ilot::replan
