#include "ilot/scenario/cell_simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/util/parallel.h"

namespace ilot::scenario {
namespace {

std::int64_t ToNs(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

/// Due time of the n-th event of a periodic source (no drift from a rounded period).
std::int64_t DueNs(double phase_s, double rate_hz, std::int64_t n) {
  return ToNs(phase_s) +
         static_cast<std::int64_t>(std::llround(static_cast<double>(n) * 1e9 / rate_hz));
}

sim::Shape Transformed(const sim::Shape& shape, const Eigen::Isometry3d& X) {
  return std::visit(
      [&](const auto& s) -> sim::Shape {
        using T = std::decay_t<decltype(s)>;
        T out = s;
        if constexpr (std::is_same_v<T, sim::Box> || std::is_same_v<T, sim::Cylinder>) {
          out.X_WB = X * s.X_WB;
        } else if constexpr (std::is_same_v<T, sim::Sphere>) {
          out.center_W = X * s.center_W;
        } else {
          out.a_W = X * s.a_W;
          out.b_W = X * s.b_W;
        }
        return out;
      },
      shape);
}

}  // namespace

double ShapeCapsuleDistance(const robot::Shape& shape, const sim::Capsule& capsule) {
  // The distance to a convex set is convex along a segment: ternary search on the parameter.
  const Eigen::Vector3d a = capsule.a_W, d = capsule.b_W - capsule.a_W;
  auto f = [&](double t) { return robot::DistanceToPoint(shape, a + t * d); };
  double lo = 0.0, hi = 1.0;
  if (d.squaredNorm() > 1e-18) {
    for (int it = 0; it < 60 && hi - lo > 1e-9; ++it) {
      const double m1 = lo + (hi - lo) / 3.0, m2 = hi - (hi - lo) / 3.0;
      if (f(m1) <= f(m2)) {
        hi = m2;
      } else {
        lo = m1;
      }
    }
  }
  const double best = std::min({f(0.0), f(1.0), f(0.5 * (lo + hi))});
  return best - capsule.radius_m;
}

void AddRobotToScene(const std::vector<robot::Shape>& shapes_W, sim::Scene* scene) {
  const sim::Rgb colour{235, 140, 30};
  for (const robot::Shape& s : shapes_W) {
    switch (s.type) {
      case robot::ShapeType::kSphere:
        scene->AddSphere(s.a, s.radius, sim::Label::kRobot, colour);
        break;
      case robot::ShapeType::kCapsule:
        scene->AddCapsule(s.a, s.b, s.radius, sim::Label::kRobot, colour);
        break;
      case robot::ShapeType::kCylinder: {
        const Eigen::Vector3d axis = s.b - s.a;
        const double len = axis.norm();
        if (len < 1e-12) {
          scene->AddSphere(s.a, s.radius, sim::Label::kRobot, colour);
          break;
        }
        Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
        X.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / len)
                         .toRotationMatrix();
        X.translation() = 0.5 * (s.a + s.b);
        scene->AddCylinder(X, s.radius, 0.5 * len, sim::Label::kRobot, colour);
        break;
      }
      case robot::ShapeType::kBox: {
        Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
        X.linear() = s.rotation;
        X.translation() = s.a;
        scene->AddBox(X, s.half, sim::Label::kRobot, colour);
        break;
      }
    }
  }
}

CellSimulator::CellSimulator(const Scenario& scenario, SimOptions options)
    : scenario_(scenario), options_(options) {
  static_scene_ = scenario_.StaticScene();
  static_scene_.MarkStatic();  // the cameras render it once
  for (const Person& p : scenario_.people) behaviours_.push_back(p.MakeBehaviour());
  for (const SensorSpec& s : scenario_.sensors) {
    switch (s.kind) {
      case sensors::SensorKind::kTof:
        device_of_sensor_.push_back(static_cast<int>(tofs_.size()));
        tofs_.emplace_back(s.tof);
        break;
      case sensors::SensorKind::kRgb:
        device_of_sensor_.push_back(static_cast<int>(rgbs_.size()));
        rgbs_.emplace_back(s.rgb);
        break;
      case sensors::SensorKind::kLidar:
        device_of_sensor_.push_back(static_cast<int>(lidars_.size()));
        lidars_.emplace_back(s.lidar);
        break;
    }
    sensor_count_.push_back(0);  // event counters
    silent_until_.push_back(0);
  }
  q_ = scenario_.q_initial;
  qdot_.assign(q_.size(), 0.0);
}

absl::StatusOr<std::unique_ptr<CellSimulator>> CellSimulator::Create(const Scenario& scenario,
                                                                     SimOptions options) {
  if (!(options.joint_rate_hz >= 100.0) || options.joint_rate_hz > 10000.0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("joint_rate_hz %g: must be in [100, 10000]", options.joint_rate_hz));
  }
  if (options.render_threads < 1 || options.render_threads > 16) {
    return absl::InvalidArgumentError(
        absl::StrFormat("render_threads %d: must be in [1, 16]", options.render_threads));
  }
  std::unique_ptr<CellSimulator> sim(new CellSimulator(scenario, options));
  if (options.run_cycle) {
    if (auto cycle = CycleTrajectory(sim->scenario_)) {
      if (absl::Status st = sim->SetTrajectory(*std::move(cycle)); !st.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat(scenario.source, ": robot.cycle: ", st.message()));
      }
    }
  }
  return sim;
}

std::optional<JointTrajectory> CellSimulator::CycleTrajectory(const Scenario& sc) {
  if (!sc.cycle) return std::nullopt;
  JointTrajectory tr;
  tr.loop = true;
  double t = 0.0;
  const auto& st = sc.cycle->stations;
  for (std::size_t i = 0; i <= st.size(); ++i) {
    const auto& q = sc.stations[static_cast<std::size_t>(st[i % st.size()])].q;
    if (i > 0) t += sc.cycle->move_s;
    tr.points.push_back({t, q});
    if (i < st.size() && sc.cycle->dwell_s > 0) {
      t += sc.cycle->dwell_s;
      tr.points.push_back({t, q});
    }
  }
  return tr;
}

bool CellSimulator::AtRobot(const std::vector<double>& q) const {
  for (std::size_t j = 0; j < q.size(); ++j) {
    if (std::abs(q[j] - q_[j]) > kReachedTolerance) return false;
  }
  return true;
}

absl::Status CellSimulator::SetTrajectory(JointTrajectory trajectory) {
  const auto& joints = scenario_.robot.joints();
  if (trajectory.points.empty()) return absl::InvalidArgumentError("trajectory has no points");
  double last_t = -1.0;
  for (std::size_t i = 0; i < trajectory.points.size(); ++i) {
    const auto& p = trajectory.points[i];
    if (p.q.size() != joints.size()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "point %d: %d joint values, the robot has %d", i, p.q.size(), joints.size()));
    }
    if (!std::isfinite(p.t_s) || p.t_s < 0 || p.t_s <= last_t) {
      return absl::InvalidArgumentError(
          absl::StrFormat("point %d: time %g s must be >= 0 and increasing", i, p.t_s));
    }
    last_t = p.t_s;
    for (std::size_t j = 0; j < joints.size(); ++j) {
      if (!std::isfinite(p.q[j]) || p.q[j] < joints[j].min - 1e-9 ||
          p.q[j] > joints[j].max + 1e-9) {
        return absl::InvalidArgumentError(
            absl::StrFormat("point %d: joint %s = %g outside its limits [%g, %g]", i,
                            joints[j].name, p.q[j], joints[j].min, joints[j].max));
      }
    }
  }
  if (trajectory.loop) {
    if (trajectory.points.size() < 2 || trajectory.points.front().q != trajectory.points.back().q) {
      return absl::InvalidArgumentError("a looping trajectory must end where it starts");
    }
  }
  AdvanceRobot(now_ns_);
  if (!trajectory.loop) {
    // Leading points where the robot already is are reached: go on from the last of them now.
    std::size_t reached = 0;
    while (reached + 1 < trajectory.points.size() && AtRobot(trajectory.points[reached].q))
      ++reached;
    if (reached > 0) {
      const double t0 = trajectory.points[reached - 1].t_s;
      trajectory.points.erase(trajectory.points.begin(),
                              trajectory.points.begin() + static_cast<std::ptrdiff_t>(reached));
      for (auto& p : trajectory.points) p.t_s -= t0;
    }
  }
  trajectory_ = std::move(trajectory);
  traj_start_q_ = q_;
  tau_s_ = 0.0;
  return absl::OkStatus();
}

void CellSimulator::SetSpeedOverride(double factor) {
  AdvanceRobot(now_ns_);
  override_ = std::isfinite(factor) ? std::clamp(factor, 0.0, 1.0) : 0.0;
}

void CellSimulator::SetProtectiveStop(bool engaged) {
  AdvanceRobot(now_ns_);
  stopped_ = engaged;
}

void CellSimulator::SetSupervisorStop(bool engaged) {
  AdvanceRobot(now_ns_);
  supervisor_stopped_ = engaged;
}

absl::Status CellSimulator::SilenceSensor(int sensor, std::int64_t until_ns) {
  if (sensor < 0 || static_cast<std::size_t>(sensor) >= scenario_.sensors.size()) {
    return absl::InvalidArgumentError(absl::StrFormat("sensor %d: the scenario has %d sensors",
                                                      sensor, scenario_.sensors.size()));
  }
  silent_until_[static_cast<std::size_t>(sensor)] = until_ns;
  return absl::OkStatus();
}

bool CellSimulator::trajectory_done() const {
  return !trajectory_ || (!trajectory_->loop && tau_s_ >= trajectory_->points.back().t_s);
}

std::vector<double> CellSimulator::TrajectoryAt(double tau) const {
  const auto& pts = trajectory_->points;
  auto lerp = [](const std::vector<double>& a, const std::vector<double>& b, double f) {
    std::vector<double> q(a.size());
    for (std::size_t j = 0; j < a.size(); ++j) q[j] = a[j] + f * (b[j] - a[j]);
    return q;
  };
  if (tau < pts.front().t_s) return lerp(traj_start_q_, pts.front().q, tau / pts.front().t_s);
  double t = tau;
  if (trajectory_->loop) {
    const double period = pts.back().t_s - pts.front().t_s;
    t = pts.front().t_s + std::fmod(tau - pts.front().t_s, period);
  }
  if (t >= pts.back().t_s) return pts.back().q;
  std::size_t k = 0;
  while (k + 2 < pts.size() && pts[k + 1].t_s <= t) ++k;
  const double f = (t - pts[k].t_s) / (pts[k + 1].t_s - pts[k].t_s);
  return lerp(pts[k].q, pts[k + 1].q, std::clamp(f, 0.0, 1.0));
}

void CellSimulator::AdvanceRobot(std::int64_t to_ns) {
  if (to_ns <= robot_ns_) return;
  const double dt = static_cast<double>(to_ns - robot_ns_) * 1e-9;
  robot_ns_ = to_ns;
  if (!trajectory_ || stopped_ || supervisor_stopped_ || override_ <= 0.0) {
    std::fill(qdot_.begin(), qdot_.end(), 0.0);
    return;
  }
  tau_s_ += override_ * dt;
  std::vector<double> q = TrajectoryAt(tau_s_);
  const auto& joints = scenario_.robot.joints();
  for (std::size_t j = 0; j < q.size(); ++j) {
    q[j] = std::clamp(q[j], joints[j].min, joints[j].max);
    qdot_[j] = (q[j] - q_[j]) / dt;
  }
  q_ = std::move(q);
}

sim::Scene CellSimulator::SceneAt(double t_s) const {
  sim::Scene scene = static_scene_;
  for (const Movable& m : scenario_.movables) {
    if (auto X = m.PoseAt(t_s)) {
      for (const Solid& s : m.solids)
        scene.Add({Transformed(s.shape, *X), sim::Label::kObstacle, s.colour, -1});
    }
  }
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    sim::AddHuman(&scene, behaviours_[i]->PoseAt(t_s), static_cast<int>(i),
                  scenario_.people[i].colour, scenario_.people[i].body);
  }
  AddRobotToScene(scenario_.RobotShapesW(q_), &scene);
  return scene;
}

sim::Scene CellSimulator::SceneNow() const { return SceneAt(now_s()); }

std::vector<sensors::SensorBundle> CellSimulator::Step(double dt_s) {
  std::vector<sensors::SensorBundle> out;
  if (!std::isfinite(dt_s) || dt_s <= 0) return out;
  const std::int64_t target = now_ns_ + std::max<std::int64_t>(1, ToNs(dt_s));
  const double joint_rate = options_.joint_rate_hz;
  std::int64_t joint_count = joint_count_;
  for (;;) {
    std::int64_t next = DueNs(0.0, joint_rate, joint_count);
    for (std::size_t s = 0; s < scenario_.sensors.size(); ++s) {
      next = std::min(next, DueNs(scenario_.sensors[s].phase_s, scenario_.sensors[s].rate_hz,
                                  sensor_count_[s]));
    }
    if (next > target) break;
    AdvanceRobot(next);
    sensors::SensorBundle b;
    b.stamp_ns = next;
    if (DueNs(0.0, joint_rate, joint_count) == next) {
      b.joints = sensors::JointState{next, q_};
      ++joint_count;
    }
    std::vector<std::size_t> due;  // sensors with a frame at this instant, in sensor order
    for (std::size_t s = 0; s < scenario_.sensors.size(); ++s) {
      const SensorSpec& spec = scenario_.sensors[s];
      if (DueNs(spec.phase_s, spec.rate_hz, sensor_count_[s]) != next) continue;
      ++sensor_count_[s];
      if (next < silent_until_[s]) continue;  // silenced: the event passes without a frame
      due.push_back(s);
    }
    if (!due.empty()) {
      const sim::Scene scene = SceneAt(static_cast<double>(next) * 1e-9);
      b.frames.resize(due.size());
      util::ParallelFor(static_cast<std::int64_t>(due.size()), options_.render_threads,
                        [&](std::int64_t k) {
                          const std::size_t s = due[static_cast<std::size_t>(k)];
                          sensors::SensorFrame& f = b.frames[static_cast<std::size_t>(k)];
                          const SensorSpec& spec = scenario_.sensors[s];
                          f.sensor = static_cast<int>(s);
                          f.kind = spec.kind;
                          f.stamp_ns = next;
                          const auto dev = static_cast<std::size_t>(device_of_sensor_[s]);
                          switch (spec.kind) {
                            case sensors::SensorKind::kTof:
                              f.depth = tofs_[dev].Render(scene);
                              break;
                            case sensors::SensorKind::kRgb:
                              f.bgr = rgbs_[dev].Render(scene);
                              break;
                            case sensors::SensorKind::kLidar:
                              f.scan = lidars_[dev].Render(scene);
                              break;
                          }
                        });
    }
    if (b.joints || !b.frames.empty()) out.push_back(std::move(b));  // none when all silenced
  }
  joint_count_ = joint_count;
  AdvanceRobot(target);
  now_ns_ = target;
  return out;
}

GroundTruth CellSimulator::Truth() const {
  GroundTruth gt;
  gt.stamp_ns = now_ns_;
  gt.min_human_robot_distance_m = std::numeric_limits<double>::infinity();
  const double t = now_s();
  const std::vector<robot::Shape> robot = scenario_.RobotShapesW(q_);
  for (std::size_t i = 0; i < behaviours_.size(); ++i) {
    PersonTruth p;
    p.person = static_cast<int>(i);
    p.pose = behaviours_[i]->PoseAt(t);
    p.capsules_W = sim::HumanBody(p.pose, scenario_.people[i].body);
    const Eigen::Vector3d floor(p.pose.position_W.x(), p.pose.position_W.y(),
                                scenario_.people[i].body.floor_z_m);
    for (std::size_t z = 0; z < scenario_.zones.size(); ++z) {
      if (scenario_.zones[z].Contains(floor)) {
        p.zone = static_cast<int>(z);
        if (scenario_.zones[z].kind == ZoneKind::kRobotOnly) gt.human_in_robot_only_zone = true;
        break;
      }
    }
    for (const sim::Capsule& c : p.capsules_W) {
      for (const robot::Shape& s : robot) {
        gt.min_human_robot_distance_m =
            std::min(gt.min_human_robot_distance_m, ShapeCapsuleDistance(s, c));
      }
    }
    gt.people.push_back(std::move(p));
  }
  gt.contact = gt.min_human_robot_distance_m <= 0.0;
  return gt;
}

}  // namespace ilot::scenario
