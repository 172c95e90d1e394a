#include "ilot/risk/safety_monitor.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace ilot::risk {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

absl::Status Finite(std::span<const double> v, const char* field) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      return absl::InvalidArgumentError(absl::StrCat(field, "[", i, "]: not finite"));
    }
  }
  return absl::OkStatus();
}

// Lookahead of the planned speed: covers the reaction time and a stop from a brisk speed.
constexpr double kMinLookaheadS = 0.3;
constexpr std::size_t kMaxLookaheadPoints = 64;
// Below this override the measured speed says little about the commanded one.
constexpr double kMinInferOverride = 0.05;

}  // namespace

bool InPolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    // On the edge a-b?
    const Eigen::Vector2d ab = b - a, ap = p - a;
    const double cross = ab.x() * ap.y() - ab.y() * ap.x();
    if (std::abs(cross) <= 1e-12 && ap.dot(ab) >= 0 && ap.dot(ab) <= ab.squaredNorm()) return true;
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      in = !in;
    }
  }
  return in;
}

absl::Status MonitorConfig::Validate() const {
  if (absl::Status st = ssm.Validate(); !st.ok()) return st;
  if (absl::Status st = fischer.Validate(); !st.ok()) return st;
  for (const auto& [v, f] : {std::pair{person_radius_m, "person_radius_m"},
                             {person_height_m, "person_height_m"},
                             {leg_height_m, "leg_height_m"},
                             {release_hold_s, "release_hold_s"},
                             {log_override_step, "log_override_step"}}) {
    if (!std::isfinite(v) || v < 0) {
      return absl::InvalidArgumentError(absl::StrCat(f, ": must be finite and >= 0, got ", v));
    }
  }
  if (!std::isfinite(floor_z_m)) return absl::InvalidArgumentError("floor_z_m: not finite");
  if (log_capacity == 0) return absl::InvalidArgumentError("log_capacity: must be > 0");
  for (const MonitorZone& z : zones) {
    if (z.polygon_0.size() < 3) {
      return absl::InvalidArgumentError(absl::StrCat("zone ", z.name, ": fewer than 3 vertices"));
    }
    for (const Eigen::Vector2d& v : z.polygon_0) {
      if (!v.allFinite()) {
        return absl::InvalidArgumentError(absl::StrCat("zone ", z.name, ": vertex not finite"));
      }
    }
  }
  return absl::OkStatus();
}

SafetyMonitor::SafetyMonitor(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                             MonitorConfig config, const util::Clock& clock)
    : robot_(robot),
      config_(std::move(config)),
      clock_(clock),
      stopping_(Stopping::FromRobot(robot.safety())),
      field_(grid) {}

absl::StatusOr<std::unique_ptr<SafetyMonitor>> SafetyMonitor::Create(
    const robot::RobotModel& robot, const grid::WorkspaceGrid& grid, MonitorConfig config,
    const std::vector<InputSpec>& inputs, const util::Clock& clock) {
  if (robot.safety().control_points.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("robot ", robot.name(), ": no safety.control_points in its file"));
  }
  if (grid.Cells() <= 0 || grid.Cells() > grid::kMaxCells || !(grid.cell_m > 0) ||
      !grid.origin_0.allFinite()) {
    return absl::InvalidArgumentError("grid: empty, too large or not finite");
  }
  if (absl::Status st = config.Validate(); !st.ok()) return st;
  std::unique_ptr<SafetyMonitor> m(new SafetyMonitor(robot, grid, std::move(config), clock));
  for (const InputSpec& in : inputs) {
    absl::StatusOr<int> i = m->watchdogs_.Add(in.name, in.deadline_ns);
    if (!i.ok()) return i.status();
  }
  m->joints_in_ = m->watchdogs_.Find("joints");
  m->grid_in_ = m->watchdogs_.Find("grid");
  m->people_in_ = m->watchdogs_.Find("people");
  m->plan_in_ = m->watchdogs_.Find("trajectory");
  return m;
}

absl::Status SafetyMonitor::OnInput(int input, int64_t source_ns) {
  return watchdogs_.Feed(input, source_ns, clock_.UnixNs());
}

absl::Status SafetyMonitor::OnJoints(int64_t source_ns, std::span<const double> q,
                                     std::span<const double> qdot) {
  const std::size_t n = robot_.joints().size();
  if (q.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("positions: ", q.size(), " values for ", n, " joints"));
  }
  if (!qdot.empty() && qdot.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("velocities: ", qdot.size(), " values for ", n, " joints"));
  }
  if (absl::Status st = Finite(q, "positions"); !st.ok()) return st;
  if (absl::Status st = Finite(qdot, "velocities"); !st.ok()) return st;
  if (joints_in_ >= 0) {
    if (absl::Status st = OnInput(joints_in_, source_ns); !st.ok()) return st;
  }
  q_.assign(q.begin(), q.end());
  qdot_.assign(n, 0.0);
  std::copy(qdot.begin(), qdot.end(), qdot_.begin());
  return absl::OkStatus();
}

absl::Status SafetyMonitor::OnGrid(int64_t source_ns, std::span<const uint32_t> cells,
                                   std::span<const uint8_t> labels, bool snapshot) {
  if (grid_in_ >= 0) {
    const int64_t now = clock_.UnixNs();
    if (source_ns > now && source_ns - now > Watchdogs::kMaxFutureNs) {
      return watchdogs_.Feed(grid_in_, source_ns, now);  // the error, nothing applied
    }
  }
  if (absl::Status st = field_.Apply(cells, labels, snapshot); !st.ok()) return st;
  grid_source_ns_ = std::max(grid_source_ns_, source_ns);
  return grid_in_ >= 0 ? OnInput(grid_in_, source_ns) : absl::OkStatus();
}

absl::Status SafetyMonitor::OnPeople(int64_t source_ns, std::vector<TrackedHuman> people) {
  for (std::size_t i = 0; i < people.size(); ++i) {
    if (!people[i].position_0.allFinite() || !people[i].velocity_0.allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat("people[", i, "]: not finite"));
    }
  }
  if (people_in_ >= 0) {
    if (absl::Status st = OnInput(people_in_, source_ns); !st.ok()) return st;
  }
  people_ = std::move(people);
  people_source_ns_ = std::max(people_source_ns_, source_ns);
  return absl::OkStatus();
}

absl::Status SafetyMonitor::OnPlan(int64_t source_ns, PlannedMotion plan) {
  const std::size_t n = robot_.joints().size();
  if (plan.q.size() != plan.t_s.size() ||
      (!plan.qdot.empty() && plan.qdot.size() != plan.q.size())) {
    return absl::InvalidArgumentError("plan: q, qdot and t_s sizes differ");
  }
  for (std::size_t i = 0; i < plan.q.size(); ++i) {
    if (plan.q[i].size() != n || (!plan.qdot.empty() && plan.qdot[i].size() != n)) {
      return absl::InvalidArgumentError(
          absl::StrCat("plan waypoint ", i, ": not ", n, " joint values"));
    }
    if (!std::isfinite(plan.t_s[i]) || (i > 0 && plan.t_s[i] < plan.t_s[i - 1])) {
      return absl::InvalidArgumentError(absl::StrCat("plan waypoint ", i, ": bad time"));
    }
    if (absl::Status st = Finite(plan.q[i], "plan.q"); !st.ok()) return st;
    if (!plan.qdot.empty()) {
      if (absl::Status st = Finite(plan.qdot[i], "plan.qdot"); !st.ok()) return st;
    }
  }
  if (plan_in_ >= 0) {
    if (absl::Status st = OnInput(plan_in_, source_ns); !st.ok()) return st;
  }
  plan_ = std::move(plan);
  plan_index_ = 0;
  return absl::OkStatus();
}

std::vector<Eigen::Vector3d> SafetyMonitor::PlannedVelocities() {
  const std::size_t n_cp = robot_.safety().control_points.size();
  std::vector<Eigen::Vector3d> best(n_cp, Eigen::Vector3d::Zero());
  if (!plan_ || plan_->q.empty() || q_.empty()) return best;
  const PlannedMotion& plan = *plan_;
  // The waypoint nearest the joint state, searching forward from the last one (the robot does
  // not move backwards along its trajectory).
  double best_d = kInf;
  std::size_t at = plan_index_;
  for (std::size_t i = plan_index_; i < plan.q.size(); ++i) {
    double d = 0;
    for (std::size_t j = 0; j < q_.size(); ++j)
      d += (plan.q[i][j] - q_[j]) * (plan.q[i][j] - q_[j]);
    if (d < best_d) {
      best_d = d;
      at = i;
    }
  }
  plan_index_ = at;
  const double horizon =
      std::max(kMinLookaheadS, config_.ssm.reaction_time_s + config_.ssm.stopping_time_s);
  std::vector<double> qd(q_.size());
  for (std::size_t i = at, used = 0; i < plan.q.size() && used < kMaxLookaheadPoints; ++i, ++used) {
    if (plan.t_s[i] - plan.t_s[at] > horizon) break;
    if (!plan.qdot.empty()) {
      qd = plan.qdot[i];
    } else {  // finite difference towards the next waypoint
      const std::size_t k = std::min(i + 1, plan.q.size() - 1);
      const std::size_t h = k == i ? (i > 0 ? i - 1 : i) : i;
      const double dt = plan.t_s[std::max(k, h)] - plan.t_s[std::min(k, h)];
      for (std::size_t j = 0; j < qd.size(); ++j) {
        qd[j] = dt > 0 ? (plan.q[std::max(k, h)][j] - plan.q[std::min(k, h)][j]) / dt : 0.0;
      }
    }
    const std::vector<ControlPointState> cps = ControlPointStates(robot_, plan.q[i], qd);
    for (std::size_t c = 0; c < n_cp; ++c) {
      if (cps[c].v_0.norm() > best[c].norm()) best[c] = cps[c].v_0;
    }
  }
  return best;
}

std::string SafetyMonitor::LatchCause(int64_t now) {
  // Trajectories matter while the robot follows one: an idle planner (no goal) sends none.
  const bool plan_running = plan_ && plan_index_ + 1 < plan_->q.size();
  if (const std::optional<int> s = watchdogs_.FirstStale(now, plan_running ? -1 : plan_in_)) {
    return "stale:" + watchdogs_.name(*s);
  }
  for (const MonitorZone& z : config_.zones) {
    if (z.kind != ZoneKind::kRobotOnly) continue;
    for (const TrackedHuman& p : people_) {
      if (InPolygon(z.polygon_0, p.position_0)) return "zone:" + z.name;
    }
    const grid::WorkspaceGrid& g = field_.grid();
    for (uint32_t c : field_.cells()) {
      const Eigen::Vector3d x = g.Center(c);
      if (x.z() - config_.floor_z_m < config_.leg_height_m && InPolygon(z.polygon_0, x.head<2>())) {
        return "zone:" + z.name;
      }
    }
  }
  return "";
}

Decision SafetyMonitor::Tick() {
  const int64_t now = clock_.UnixNs();
  Decision d;
  d.sequence = ++sequence_;
  d.time_ns = now;
  d.source_ns = std::max(grid_source_ns_, people_source_ns_);
  for (int i = 0; i < watchdogs_.size(); ++i) d.ages.push_back({i, watchdogs_.Age(i, now)});

  // Speed and separation at every control point.
  double override_factor = 1.0;
  std::string separation_cause;
  if (!q_.empty()) {
    const std::vector<ControlPointState> cps = ControlPointStates(robot_, q_, qdot_);
    const std::vector<Eigen::Vector3d> planned = PlannedVelocities();
    const SsmParams& ssm = config_.ssm;
    for (std::size_t c = 0; c < cps.size(); ++c) {
      const ControlPointState& cp = cps[c];
      const double r = cp.point->radius_m;
      ControlPointRisk pr;
      pr.name = cp.point->name;
      pr.p_0 = cp.p_0;
      const HumanField::Nearest nearest = field_.Query(cp.p_0);
      double dist = nearest.distance_m;  // to the human, before the robot's body radius
      Eigen::Vector3d u = Eigen::Vector3d::Zero();
      Eigen::Vector3d human_at = nearest.human_0;
      pr.human_source = nearest.any ? "cells" : "";
      if (nearest.any && (nearest.human_0 - cp.p_0).norm() > 1e-9) {
        u = (nearest.human_0 - cp.p_0).normalized();
      }
      // Tracked people as vertical cylinders.
      const double z = cp.p_0.z() - config_.floor_z_m;
      const double dz = std::max({0.0, -z, z - config_.person_height_m});
      for (const TrackedHuman& p : people_) {
        const Eigen::Vector2d to = p.position_0 - cp.p_0.head<2>();
        const double dh = std::max(0.0, to.norm() - config_.person_radius_m);
        const double d3 = std::hypot(dh, dz);
        if (d3 < dist) {
          dist = d3;
          human_at = Eigen::Vector3d(p.position_0.x(), p.position_0.y(), cp.p_0.z());
          pr.human_source = "track:" + std::to_string(p.id);
          u = to.norm() > 1e-9 ? Eigen::Vector3d(to.x(), to.y(), 0).normalized()
                               : Eigen::Vector3d::Zero();
        }
      }
      const bool anyone = std::isfinite(dist);
      // The measured velocity of the tracked person nearest the human point.
      Eigen::Vector3d v_human = Eigen::Vector3d::Zero();
      if (anyone && ssm.measured_human_speed) {
        double best = config_.person_radius_m + 0.5;
        for (const TrackedHuman& p : people_) {
          const double dp = (p.position_0 - human_at.head<2>()).norm();
          if (dp <= best) {
            best = dp;
            v_human = Eigen::Vector3d(p.velocity_0.x(), p.velocity_0.y(), 0);
          }
        }
      }
      const double v_h_measured = ssm.directional ? std::max(0.0, -v_human.dot(u)) : v_human.norm();
      pr.human_speed_mps = std::max(ssm.default_human_speed_mps, v_h_measured);
      // The robot's own speed, scaled back by the override it moves under, bounds the planned
      // one from below: a trajectory the monitor was not shown is limited too.
      const Eigen::Vector3d measured = cp.v_0 / std::max(last_.speed_override, kMinInferOverride);
      const Eigen::Vector3d& v_plan = measured.norm() > planned[c].norm() ? measured : planned[c];
      pr.planned_speed_mps = ssm.directional ? std::max(0.0, v_plan.dot(u)) : v_plan.norm();
      pr.separation_m = anyone ? std::max(0.0, dist - r) : kInf;
      pr.human_0 = human_at;
      pr.allowed_speed_mps = AllowedSpeed(ssm, stopping_, pr.separation_m, pr.human_speed_mps);
      pr.margin_m =
          anyone ? SeparationMargin(ssm, stopping_, pr.separation_m, pr.human_speed_mps) : kInf;
      pr.ksp = Evaluate(config_.fischer, anyone ? dist : kInf, r, z, robot_.safety().moving_mass_kg,
                        cp.v_0, v_human, anyone ? u : Eigen::Vector3d::Zero());
      override_factor =
          std::min(override_factor, SpeedRatio(pr.allowed_speed_mps, pr.planned_speed_mps));
      if (!(pr.margin_m > 0) && separation_cause.empty())
        separation_cause = "separation:" + pr.name;
      d.points.push_back(std::move(pr));
    }
  }

  // Latched stops (stale inputs, robot-only zones).
  const int64_t hold_ns = static_cast<int64_t>(config_.release_hold_s * 1e9);
  const std::string cause = LatchCause(now);
  if (!cause.empty()) {
    latched_ = cause;
    awaiting_reset_ = false;
    clear_since_ns_ = -1;
  } else if (!latched_.empty()) {
    if (clear_since_ns_ < 0) clear_since_ns_ = now;
    if (now - clear_since_ns_ >= hold_ns) {
      if (config_.reset_required) {
        awaiting_reset_ = true;
      } else {
        latched_.clear();
      }
    }
  }
  // Separation stops release by themselves.
  if (!separation_cause.empty()) {
    separation_stop_ = true;
    separation_reason_ = separation_cause;
    separation_clear_since_ns_ = -1;
  } else if (separation_stop_) {
    if (separation_clear_since_ns_ < 0) separation_clear_since_ns_ = now;
    if (now - separation_clear_since_ns_ >= hold_ns) separation_stop_ = false;
  }

  d.stop = !latched_.empty() || separation_stop_;
  d.awaiting_reset = awaiting_reset_;
  if (d.stop) {
    d.speed_override = 0.0;
    d.reason = !latched_.empty() ? latched_ : separation_reason_;
  } else {
    d.speed_override = override_factor;
    d.reason = override_factor < 1.0 ? "ssm" : "";
  }
  // The override is compared with the last logged one, so slow drifts are logged once they
  // add up to a step.
  d.changed = sequence_ == 1 || d.stop != last_.stop || d.reason != last_.reason ||
              std::abs(d.speed_override - logged_override_) >= config_.log_override_step ||
              (d.speed_override == 1.0) != (logged_override_ == 1.0);
  if (d.changed) {
    logged_override_ = d.speed_override;
    log_.push_back(d);
    while (log_.size() > config_.log_capacity) log_.pop_front();
  }
  last_ = d;
  return d;
}

absl::Status SafetyMonitor::Reset() {
  if (latched_.empty()) return absl::OkStatus();
  const std::string cause = LatchCause(clock_.UnixNs());
  if (!cause.empty()) {
    return absl::FailedPreconditionError(absl::StrCat("the stop's cause persists: ", cause));
  }
  latched_.clear();
  awaiting_reset_ = false;
  clear_since_ns_ = -1;
  return absl::OkStatus();
}

}  // namespace ilot::risk
