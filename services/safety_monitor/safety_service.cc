#include "safety_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/grid_convert.h"
#include "ilot/rpc/server.h"

namespace ilot::safetysvc {
namespace {

constexpr std::chrono::milliseconds kCallTimeout{50};
constexpr int64_t kLivenessPeriodNs = 20'000'000;
constexpr int kStateForwardTicks = 5;  // joint state to planning every 5 control ticks

void SetVec(const Eigen::Vector3d& v, v1::Vec3* p) {
  p->set_x(v.x());
  p->set_y(v.y());
  p->set_z(v.z());
}

std::span<const double> Span(const google::protobuf::RepeatedField<double>& r) {
  return {r.data(), static_cast<std::size_t>(r.size())};
}

void ToProto(const risk::ControlPointRisk& r, v1::ControlPointRisk* p) {
  p->set_name(r.name);
  SetVec(r.p_0, p->mutable_position_m());
  p->set_separation_m(r.separation_m);
  p->set_human_speed_mps(r.human_speed_mps);
  p->set_planned_speed_mps(r.planned_speed_mps);
  p->set_allowed_speed_mps(r.allowed_speed_mps);
  p->set_margin_m(r.margin_m);
  p->set_k(r.ksp.k);
  p->set_s(r.ksp.s);
  p->set_p(r.ksp.p);
  if (!r.human_source.empty()) SetVec(r.human_0, p->mutable_nearest_human_m());
  p->set_human_source(r.human_source);
}

// The part of a stop reason before ':' (stale, zone, separation): the metric's label, so the
// label set stays small whatever the cell names its sensors and zones.
std::string ReasonKind(const std::string& reason) { return reason.substr(0, reason.find(':')); }

}  // namespace

absl::StatusOr<std::unique_ptr<SafetyServiceImpl>> SafetyServiceImpl::Create(
    scenario::Scenario scenario, robot::RobotModel planning_robot, Endpoints endpoints,
    std::shared_ptr<const rpc::Credentials> credentials, prometheus::Registry& registry,
    const util::Clock& clock) {
  if (absl::Status st = scenario::CheckPlanningRobot(scenario, planning_robot); !st.ok()) return st;
  scenario::MonitorSetup setup =
      scenario::SafetySetup(scenario, scenario.safety.rates.control_rate_hz);
  std::unique_ptr<SafetyServiceImpl> s(
      new SafetyServiceImpl(std::move(scenario), std::move(planning_robot), setup,
                            std::move(endpoints), std::move(credentials), registry, clock));
  auto monitor = risk::SafetyMonitor::Create(s->scenario_.robot, s->scenario_.grid, setup.config,
                                             setup.inputs, clock);
  if (!monitor.ok()) return monitor.status();
  s->monitor_ = *std::move(monitor);
  return s;
}

SafetyServiceImpl::SafetyServiceImpl(scenario::Scenario scenario, robot::RobotModel planning_robot,
                                     scenario::MonitorSetup setup, Endpoints endpoints,
                                     std::shared_ptr<const rpc::Credentials> credentials,
                                     prometheus::Registry& registry, const util::Clock& clock)
    : scenario_(std::move(scenario)),
      planning_robot_(std::move(planning_robot)),
      setup_(std::move(setup)),
      endpoints_(std::move(endpoints)),
      credentials_(std::move(credentials)),
      clock_(clock),
      X_0W_(scenario_.X_W0().inverse()),
      controller_(
          v1::ControllerService::NewStub(rpc::MakeChannel(endpoints_.controller, *credentials_))),
      planning_(v1::PlanningService::NewStub(rpc::MakeChannel(endpoints_.planning, *credentials_))),
      separation_(prometheus::BuildGauge()
                      .Name("ilot_safety_separation_meters")
                      .Help("Separation between a control point and the nearest person")
                      .Register(registry)),
      risk_k_(prometheus::BuildGauge()
                  .Name("ilot_safety_risk_k")
                  .Help("Fischer's hazardous-event probability K at a control point")
                  .Register(registry)),
      risk_s_(prometheus::BuildGauge()
                  .Name("ilot_safety_risk_s")
                  .Help("Fischer's severity S at a control point")
                  .Register(registry)),
      risk_p_(prometheus::BuildGauge()
                  .Name("ilot_safety_risk_p")
                  .Help("Fischer's probability P at a control point")
                  .Register(registry)),
      input_age_(prometheus::BuildGauge()
                     .Name("ilot_safety_input_age_seconds")
                     .Help("Age of each input's newest data (-1 before the first)")
                     .Register(registry)),
      override_(prometheus::BuildGauge()
                    .Name("ilot_safety_speed_override")
                    .Help("Speed override commanded to the controller, [0, 1]")
                    .Register(registry)
                    .Add({})),
      stops_(prometheus::BuildCounter()
                 .Name("ilot_safety_protective_stops_total")
                 .Help("Protective stops by reason (stale, zone, separation)")
                 .Register(registry)),
      rejected_inputs_(prometheus::BuildCounter()
                           .Name("ilot_safety_rejected_inputs_total")
                           .Help("Input messages the monitor refused, by input")
                           .Register(registry)),
      latency_(prometheus::BuildHistogram()
                   .Name("ilot_safety_e2e_latency_seconds")
                   .Help("Sensor source timestamp to the command sent to the controller")
                   .Register(registry)
                   .Add({}, prometheus::Histogram::BucketBoundaries{0.005, 0.01, 0.02, 0.033, 0.05,
                                                                    0.1, 0.2, 0.5, 1.0})) {}

SafetyServiceImpl::~SafetyServiceImpl() { Close(); }

void SafetyServiceImpl::Start() {
  const char* log = "safety-monitor";
  std::shared_ptr<v1::PerceptionService::Stub> perception =
      v1::PerceptionService::NewStub(rpc::MakeChannel(endpoints_.perception, *credentials_));
  std::shared_ptr<v1::CSpaceService::Stub> cspace =
      v1::CSpaceService::NewStub(rpc::MakeChannel(endpoints_.cspace, *credentials_));
  grid_follower_ = std::make_unique<rpc::StreamFollower<v1::GridDelta>>(
      log, "perception GridUpdates at " + endpoints_.perception,
      [perception](grpc::ClientContext* c) { return perception->GridUpdates(c, {}); },
      [this](const v1::GridDelta& d) { OnGrid(d); });
  people_follower_ = std::make_unique<rpc::StreamFollower<v1::PeopleUpdate>>(
      log, "perception People at " + endpoints_.perception,
      [perception](grpc::ClientContext* c) { return perception->People(c, {}); },
      [this](const v1::PeopleUpdate& u) { OnPeople(u); });
  const int cspace_in = monitor_->input("cspace");
  cspace_follower_ = std::make_unique<rpc::StreamFollower<v1::CSpaceUpdate>>(
      log, "cspace Subscribe at " + endpoints_.cspace,
      [cspace](grpc::ClientContext* c) { return cspace->Subscribe(c, {}); },
      [this, cspace_in](const v1::CSpaceUpdate& u) {
        std::lock_guard<std::mutex> lock(mu_);
        if (cspace_in < 0) return;
        if (absl::Status st = monitor_->OnInput(cspace_in, u.source().source_time_unix_ns());
            !st.ok()) {
          RejectLocked("cspace", st);
        }
      });
  trajectory_follower_ = std::make_unique<rpc::StreamFollower<v1::Trajectory>>(
      log, "planning Trajectories at " + endpoints_.planning,
      [this](grpc::ClientContext* c) { return planning_->Trajectories(c, {}); },
      [this](const v1::Trajectory& t) { OnTrajectory(t); });
  threads_.emplace_back([this, perception] { SensorLivenessLoop(*perception); });
  threads_.emplace_back([this] { ControlLoop(); });
}

void SafetyServiceImpl::Close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (closed_) return;
    closed_ = true;
  }
  stop_.request_stop();
  decisions_cv_.notify_all();
  risk_.Close();
  if (grid_follower_) grid_follower_->Close();
  if (people_follower_) people_follower_->Close();
  if (cspace_follower_) cspace_follower_->Close();
  if (trajectory_follower_) trajectory_follower_->Close();
  for (std::thread& t : threads_) t.join();
  threads_.clear();
}

void SafetyServiceImpl::RejectLocked(const char* input, const absl::Status& st) {
  ++rejected_;
  rejected_inputs_.Add({{"input", input}}).Increment();
  rpc::Log("safety-monitor", "WARN", absl::StrCat(input, " refused: ", st.message()));
}

void SafetyServiceImpl::OnGrid(const v1::GridDelta& d) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!(rpc::FromProto(d.grid()) == scenario_.grid)) {
    RejectLocked("grid", absl::InvalidArgumentError(
                             "grid: differs from the scenario's (start perception with the same "
                             "scenario and --grid)"));
    return;
  }
  const auto* labels = reinterpret_cast<const uint8_t*>(d.labels().data());
  const absl::Status st = monitor_->OnGrid(
      d.header().source_time_unix_ns(),
      std::span<const uint32_t>(d.cells().data(), static_cast<std::size_t>(d.cells_size())),
      std::span<const uint8_t>(labels, d.labels().size()), d.snapshot());
  if (!st.ok()) {
    RejectLocked("grid", st);
    return;
  }
  WakeControlLocked();
}

void SafetyServiceImpl::OnPeople(const v1::PeopleUpdate& u) {
  std::vector<risk::TrackedHuman> people;
  for (const v1::TrackedPersonState& p : u.people()) {
    const Eigen::Vector3d pos = X_0W_ * Eigen::Vector3d(p.position_m().x(), p.position_m().y(), 0);
    const Eigen::Vector3d vel =
        X_0W_.linear() * Eigen::Vector3d(p.velocity_mps().x(), p.velocity_mps().y(), 0);
    people.push_back({p.id(), pos.head<2>(), vel.head<2>()});
  }
  std::lock_guard<std::mutex> lock(mu_);
  const int64_t t = u.header().source_time_unix_ns();
  if (absl::Status st = monitor_->OnPeople(t, std::move(people)); !st.ok()) {
    RejectLocked("people", st);
    return;
  }
  // Perception sends a people update after every fused update and grid deltas only for
  // changes: in a still cell this is what says the grid is current.
  if (absl::Status st = monitor_->OnGridCurrent(t); !st.ok()) RejectLocked("grid", st);
}

void SafetyServiceImpl::OnTrajectory(const v1::Trajectory& t) {
  const robot::RobotModel& robot = planning_robot_;
  const auto n_plan = static_cast<std::size_t>(robot.planning_dofs());
  const std::size_t n = robot.joints().size();
  risk::PlannedMotion plan;
  v1::JointTrajectory jt;
  for (int i = 0; i < t.waypoints_size(); ++i) {
    const v1::TrajectoryWaypoint& w = t.waypoints(i);
    if (static_cast<std::size_t>(w.q_size()) != n_plan ||
        (w.qdot_size() != 0 && static_cast<std::size_t>(w.qdot_size()) != n_plan)) {
      std::lock_guard<std::mutex> lock(mu_);
      RejectLocked("trajectory", absl::InvalidArgumentError(absl::StrCat(
                                     "waypoints[", i, "]: not ", n_plan, " planning joints")));
      return;
    }
    std::vector<double> q = robot.FullConfig(Span(w.q()));
    std::vector<double> qdot(n, 0.0);
    for (int j = 0; j < w.qdot_size(); ++j) {
      qdot[static_cast<std::size_t>(robot.axes()[static_cast<std::size_t>(j)].joint)] = w.qdot(j);
    }
    // The plan's first waypoint (t = 0) is where the robot was when planning began; sent as
    // such the controller would jump back to it. Left out, the controller approaches the next
    // waypoint from where the robot is (controller.proto SetTrajectory).
    if (!(i == 0 && w.t_s() <= 0.0 && t.waypoints_size() > 1)) {
      v1::TrajectoryWaypoint* out = jt.add_waypoints();
      out->mutable_q()->Assign(q.begin(), q.end());
      out->mutable_qdot()->Assign(qdot.begin(), qdot.end());
      out->set_t_s(w.t_s());
    }
    plan.q.push_back(std::move(q));
    plan.qdot.push_back(std::move(qdot));
    plan.t_s.push_back(w.t_s());
  }
  if (plan.q.empty()) return;
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, kCallTimeout);
  jt.set_source_time_unix_ns(std::max<int64_t>(0, t.header().source_time_unix_ns()));
  v1::SetTrajectoryResponse resp;
  const grpc::Status st = controller_->SetTrajectory(&ctx, jt, &resp);
  std::lock_guard<std::mutex> lock(mu_);
  if (!st.ok()) {
    RejectLocked("trajectory", absl::UnavailableError(
                                   absl::StrCat("controller refused it: ", st.error_message())));
    return;
  }
  ++forwarded_;
  if (absl::Status s = monitor_->OnPlan(t.header().source_time_unix_ns(), std::move(plan));
      !s.ok()) {
    RejectLocked("trajectory", s);
  }
  if (t.header().source_time_unix_ns() > 0) {
    latency_.Observe(static_cast<double>(clock_.UnixNs() - t.header().source_time_unix_ns()) *
                     1e-9);
  }
}

void SafetyServiceImpl::SensorLivenessLoop(v1::PerceptionService::Stub& perception) {
  while (!stop_.stop_requested()) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, kCallTimeout);
    v1::PerceptionStats stats;
    if (perception.GetStats(&ctx, {}, &stats).ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      for (const v1::SensorStats& s : stats.sensors()) {
        const int in = monitor_->input("sensor:" + s.name());
        if (in < 0 || s.last_source_time_unix_ns() <= 0) continue;
        if (absl::Status st = monitor_->OnInput(in, s.last_source_time_unix_ns()); !st.ok()) {
          RejectLocked("sensor", st);
        }
      }
    }
    clock_.SleepFor(kLivenessPeriodNs, stop_.get_token());
  }
}

void SafetyServiceImpl::ControlLoop() {
  const auto period = static_cast<int64_t>(1e9 / setup_.control_rate_hz);
  const robot::RobotModel& robot = planning_robot_;
  int64_t next = clock_.MonotonicNs();
  for (uint64_t tick = 0; !stop_.stop_requested(); ++tick) {
    v1::ControllerState cs;
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, kCallTimeout);
    const bool got = controller_->GetState(&ctx, {}, &cs).ok();
    risk::Decision d;
    v1::RiskSample sample;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (got) {
        if (absl::Status st = monitor_->OnJoints(
                cs.source_time_unix_ns(), Span(cs.positions_rad_or_m()), Span(cs.velocities()));
            !st.ok()) {
          RejectLocked("joints", st);
        }
      }
      d = monitor_->Tick();
      ++ticks_;
      if (d.changed) {
        decisions_.push_back(ToProtoLocked(d));
        ++logged_;
        while (decisions_.size() > kDecisionBacklog) decisions_.pop_front();
        decisions_cv_.notify_all();
      }
      sample.mutable_header()->set_sequence(d.sequence);
      sample.mutable_header()->set_source_time_unix_ns(d.source_ns);
      sample.mutable_header()->set_publish_time_unix_ns(d.time_ns);
      sample.set_speed_override(d.speed_override);
      sample.set_protective_stop(d.stop);
      for (const risk::ControlPointRisk& r : d.points) ToProto(r, sample.add_points());
    }
    risk_.Publish(sample);
    Command(d);
    UpdateMetrics(d);
    if (got && tick % kStateForwardTicks == 0) {
      v1::RobotState state;
      state.mutable_header()->set_sequence(tick / kStateForwardTicks + 1);
      state.mutable_header()->set_source_time_unix_ns(cs.source_time_unix_ns());
      for (const robot::CSpaceAxis& a : robot.axes()) {
        state.add_positions(cs.positions_rad_or_m(a.joint));
      }
      *state.mutable_all_positions_rad_or_m() = cs.positions_rad_or_m();
      grpc::ClientContext pctx;
      rpc::SetDeadline(pctx, kCallTimeout);
      v1::SetRobotStateResponse presp;
      (void)planning_->SetRobotState(&pctx, state, &presp);  // planning's absence is watched
    }
    next += period;
    const int64_t now = clock_.MonotonicNs();
    if (now > next + period) next = now;  // overran: no burst of catch-up ticks
    // Sleep until the next tick, or until new human data arrives (WakeControl): the decision on
    // a fresh grid then costs no wait for the tick.
    std::stop_source wake;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (wake_pending_) {
        wake_pending_ = false;
        continue;
      }
      wake_ = &wake;
    }
    std::stop_callback on_close(stop_.get_token(), [&wake] { wake.request_stop(); });
    clock_.SleepUntil(next, wake.get_token());
    {
      std::lock_guard<std::mutex> lock(mu_);
      wake_ = nullptr;
      wake_pending_ = false;
    }
    if (stop_.stop_requested()) break;
  }
}

void SafetyServiceImpl::WakeControlLocked() {
  if (wake_ != nullptr) {
    wake_->request_stop();
  } else {
    wake_pending_ = true;
  }
}

void SafetyServiceImpl::Command(const risk::Decision& d) {
  bool ok = true;
  if (d.stop != stopped_) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, kCallTimeout);
    v1::ProtectiveStopRequest req;
    req.set_engaged(d.stop);
    v1::ControllerState resp;
    const grpc::Status st = controller_->ProtectiveStop(&ctx, req, &resp);
    if (st.ok()) {
      stopped_ = d.stop;
    } else {
      ok = false;
      rpc::Log("safety-monitor", "ERROR",
               absl::StrCat("protective stop ", d.stop ? "engage" : "release",
                            " failed: ", st.error_message()));
    }
  }
  // Every tick: the override, which is also the controller's heartbeat.
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, kCallTimeout);
  v1::SpeedOverrideRequest req;
  req.set_factor(d.speed_override);
  req.set_source_time_unix_ns(std::max<int64_t>(0, d.source_ns));
  v1::ControllerState resp;
  ok = controller_->SetSpeedOverride(&ctx, req, &resp).ok() && ok;
  if (ok && d.source_ns > 0) {
    latency_.Observe(static_cast<double>(clock_.UnixNs() - d.source_ns) * 1e-9);
  }
  std::lock_guard<std::mutex> lock(mu_);
  controller_connected_ = ok;
}

void SafetyServiceImpl::UpdateMetrics(const risk::Decision& d) {
  override_.Set(d.speed_override);
  for (const risk::ControlPointRisk& r : d.points) {
    const std::map<std::string, std::string> label{{"point", r.name}};
    separation_.Add(label).Set(r.separation_m);
    risk_k_.Add(label).Set(r.ksp.k);
    risk_s_.Add(label).Set(r.ksp.s);
    risk_p_.Add(label).Set(r.ksp.p);
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const risk::InputAge& a : d.ages) {
      input_age_.Add({{"input", monitor_->watchdogs().name(a.input)}})
          .Set(a.age_ns == std::numeric_limits<int64_t>::max()
                   ? -1.0
                   : static_cast<double>(a.age_ns) * 1e-9);
    }
  }
  if (d.changed && d.stop) stops_.Add({{"reason", ReasonKind(d.reason)}}).Increment();
}

v1::SafetyDecision SafetyServiceImpl::ToProtoLocked(const risk::Decision& d) const {
  v1::SafetyDecision p;
  p.mutable_header()->set_sequence(d.sequence);
  p.mutable_header()->set_source_time_unix_ns(d.source_ns);
  p.mutable_header()->set_publish_time_unix_ns(d.time_ns);
  p.set_speed_override(d.speed_override);
  p.set_protective_stop(d.stop);
  p.set_reason(d.reason);
  p.set_awaiting_reset(d.awaiting_reset);
  const risk::Watchdogs& w = monitor_->watchdogs();
  for (const risk::InputAge& a : d.ages) {
    v1::InputAge* ia = p.add_inputs();
    ia->set_input(w.name(a.input));
    ia->set_age_ns(a.age_ns == std::numeric_limits<int64_t>::max() ? -1 : a.age_ns);
    ia->set_deadline_ns(w.deadline_ns(a.input));
    ia->set_stale(a.age_ns > w.deadline_ns(a.input));
  }
  return p;
}

void SafetyServiceImpl::FillStateLocked(v1::SafetyState* s) const {
  const risk::Decision& last = monitor_->last();
  *s->mutable_last() = ToProtoLocked(last);
  *s->mutable_inputs() = s->last().inputs();
  s->set_controller_connected(controller_connected_);
  s->set_decisions(ticks_);
  s->set_trajectories_forwarded(forwarded_);
  s->set_rejected_inputs(rejected_);
  for (const risk::ControlPointRisk& r : last.points) ToProto(r, s->add_points());
}

grpc::Status SafetyServiceImpl::Decisions(grpc::ServerContext* ctx,
                                          const v1::SubscribeDecisionsRequest* /*req*/,
                                          grpc::ServerWriter<v1::SafetyDecision>* writer) {
  // A cursor over the decisions logged since start: decisions_ holds the newest ones, the
  // first of them being number logged_ - decisions_.size().
  uint64_t next = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    next = logged_ - std::min<uint64_t>(decisions_.size(), kDecisionReplay);
  }
  std::vector<v1::SafetyDecision> batch;
  while (true) {
    batch.clear();
    {
      std::unique_lock<std::mutex> lock(mu_);
      decisions_cv_.wait_for(lock, std::chrono::milliseconds(200),
                             [&] { return closed_ || logged_ > next; });
      if (closed_) return grpc::Status(grpc::StatusCode::UNAVAILABLE, "shutting down");
      if (ctx->IsCancelled()) return grpc::Status::CANCELLED;
      const uint64_t first = logged_ - decisions_.size();
      if (next < first) {
        return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                            "fell behind by more than the decision backlog: subscribe again");
      }
      for (uint64_t i = next; i < logged_; ++i) batch.push_back(decisions_[i - first]);
      next = logged_;
    }
    for (const v1::SafetyDecision& d : batch) {
      if (!writer->Write(d)) return grpc::Status::CANCELLED;
    }
  }
}

grpc::Status SafetyServiceImpl::Risk(grpc::ServerContext* ctx,
                                     const v1::SubscribeRiskRequest* /*req*/,
                                     grpc::ServerWriter<v1::RiskSample>* writer) {
  return risk_.Serve(ctx, writer, risk_.Subscribe());
}

grpc::Status SafetyServiceImpl::GetState(grpc::ServerContext* /*ctx*/,
                                         const v1::GetSafetyStateRequest* /*req*/,
                                         v1::SafetyState* resp) {
  std::lock_guard<std::mutex> lock(mu_);
  FillStateLocked(resp);
  return grpc::Status::OK;
}

grpc::Status SafetyServiceImpl::Reset(grpc::ServerContext* /*ctx*/,
                                      const v1::SafetyResetRequest* /*req*/,
                                      v1::SafetyState* resp) {
  std::lock_guard<std::mutex> lock(mu_);
  if (absl::Status st = monitor_->Reset(); !st.ok()) return rpc::ToGrpc(st);
  rpc::Log("safety-monitor", "INFO", "operator reset");
  FillStateLocked(resp);
  return grpc::Status::OK;
}

}  // namespace ilot::safetysvc
