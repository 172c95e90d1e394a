#include "sim_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/security.h"
#include "ilot/rpc/server.h"
#include "sim_convert.h"

namespace ilot::simsvc {
namespace {

constexpr char kNoCommandYet[] = "no command from the supervisor yet";

}  // namespace

absl::StatusOr<std::unique_ptr<SimServiceImpl>> SimServiceImpl::Create(
    std::unique_ptr<scenario::CellSimulator> sim, SimServiceOptions options,
    prometheus::Registry& registry, const util::Clock& clock) {
  if (sim == nullptr) return absl::InvalidArgumentError("sim service: no simulator");
  if (!std::isfinite(options.realtime_factor) || options.realtime_factor <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sim service: realtime_factor must be finite and > 0, got ", options.realtime_factor));
  }
  const std::int64_t d = options.supervisor_deadline_ns;
  if (d != 0 && (d < 1'000'000 || d > SimServiceOptions::kMaxSupervisorDeadlineNs)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sim service: supervisor_deadline_ns must be 0 (no supervision) or in [1e6, ",
                     SimServiceOptions::kMaxSupervisorDeadlineNs, "], got ", d));
  }
  return std::unique_ptr<SimServiceImpl>(
      new SimServiceImpl(std::move(sim), options, registry, clock));
}

SimServiceImpl::SimServiceImpl(std::unique_ptr<scenario::CellSimulator> sim,
                               SimServiceOptions options, prometheus::Registry& registry,
                               const util::Clock& clock)
    : sim_(std::move(sim)),
      realtime_factor_(options.realtime_factor),
      supervisor_deadline_ns_(options.supervisor_deadline_ns),
      clock_(clock),
      published_(prometheus::BuildCounter()
                     .Name("ilot_sim_published_total")
                     .Help("Sensor stream messages produced, by kind (before fan-out)")
                     .Register(registry)),
      dropped_(prometheus::BuildCounter()
                   .Name("ilot_sim_dropped_total")
                   .Help("Sensor stream messages dropped for subscribers that fell behind")
                   .Register(registry)
                   .Add({})),
      overruns_(prometheus::BuildCounter()
                    .Name("ilot_sim_overruns_total")
                    .Help("Times the simulation fell more than a second behind the wall clock "
                          "and gave up catching up")
                    .Register(registry)
                    .Add({})),
      supervisor_timeouts_(prometheus::BuildCounter()
                               .Name("ilot_controller_supervisor_timeouts_total")
                               .Help("Times no command from the supervisor arrived within its "
                                     "deadline and the controller held the robot")
                               .Register(registry)
                               .Add({})),
      command_latency_(prometheus::BuildHistogram()
                           .Name("ilot_controller_command_latency_seconds")
                           .Help("Sensor source time to the controller receiving the command "
                                 "derived from it (trajectories and speed overrides with a "
                                 "known source time)")
                           .Register(registry)
                           .Add({}, prometheus::Histogram::BucketBoundaries{
                                        0.001, 0.0025, 0.005, 0.01, 0.015, 0.02, 0.025, 0.033, 0.05,
                                        0.075, 0.1, 0.25, 0.5, 1.0, 2.5})) {
  if (supervisor_deadline_ns_ > 0) {
    sim_->SetSupervisorStop(true);  // held until the supervisor's first command
    supervisor_reason_ = kNoCommandYet;
  }
}

SimServiceImpl::~SimServiceImpl() { Close(); }

void SimServiceImpl::Start() {
  {
    std::lock_guard<std::mutex> lock(sim_mu_);
    epoch_unix_ns_ = clock_.UnixNs() - sim_->now_ns();
    pace_wall0_ = clock_.MonotonicNs();
    pace_sim0_ = sim_->now_ns();
    started_ = true;
  }
  thread_ = std::thread([this] { Run(); });
}

void SimServiceImpl::Close() {
  {
    std::lock_guard<std::mutex> lock(subs_mu_);
    stop_ = true;
  }
  stop_source_.request_stop();
  subs_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SimServiceImpl::Run() {
  constexpr std::int64_t kMaxLagNs = 1'000'000'000;
  const std::stop_token stop = stop_source_.get_token();
  std::int64_t wall0 = 0, sim0 = 0;
  {
    std::lock_guard<std::mutex> lock(sim_mu_);
    wall0 = pace_wall0_;
    sim0 = pace_sim0_;
  }
  std::int64_t sim_ns = sim0;
  while (true) {
    const std::int64_t next = sim_ns + kStepNs;
    const std::int64_t due =
        wall0 + static_cast<std::int64_t>(static_cast<double>(next - sim0) / realtime_factor_);
    if (!clock_.SleepUntil(due, stop)) return;
    if (const std::int64_t now = clock_.MonotonicNs(); now - due > kMaxLagNs) {
      // too slow: drop the debt
      overruns_.Increment();
      rpc::Log("ilot-sim", "WARN", "more than 1 s behind the clock; not catching up");
      wall0 = now;
      sim0 = sim_ns;
      std::lock_guard<std::mutex> lock(sim_mu_);
      pace_wall0_ = wall0;
      pace_sim0_ = sim0;
      // The simulated time the debt stood for is skipped on the unix time line (the epoch
      // moves forward by it): source times keep up with the clock again, as consumers' skew
      // bounds and watchdogs expect, and stay increasing; the scenario does not jump.
      epoch_unix_ns_ +=
          static_cast<std::int64_t>(static_cast<double>(now - due) * realtime_factor_);
    }
    std::vector<sensors::SensorBundle> bundles;
    {
      std::lock_guard<std::mutex> lock(sim_mu_);
      CheckSupervisorLocked();  // before the step: a silent supervisor holds this step already
      bundles = sim_->Step(static_cast<double>(kStepNs) * 1e-9);
      sim_ns = sim_->now_ns();
    }
    std::vector<std::unique_ptr<v1::SensorInput>> out;
    for (const sensors::SensorBundle& b : bundles) {
      if (b.joints) {
        auto m = std::make_unique<v1::SensorInput>();
        *m->mutable_joint_state() = ToProto(*b.joints, epoch_unix_ns_);
        published_.Add({{"kind", "joint_state"}}).Increment();
        out.push_back(std::move(m));
      }
      for (const sensors::SensorFrame& f : b.frames) {
        auto m = std::make_unique<v1::SensorInput>();
        *m->mutable_frame() = ToProto(f, sim_->scenario(), epoch_unix_ns_);
        published_.Add({{"kind", sensors::ToString(f.kind)}}).Increment();
        out.push_back(std::move(m));
      }
    }
    Fanout(std::move(out));
  }
}

void SimServiceImpl::Fanout(std::vector<std::unique_ptr<v1::SensorInput>> messages) {
  if (messages.empty()) return;
  {
    std::lock_guard<std::mutex> lock(subs_mu_);
    for (auto it = subscribers_.begin(); it != subscribers_.end(); ++it) {
      const bool last = std::next(it) == subscribers_.end();
      for (std::unique_ptr<v1::SensorInput>& m : messages) {
        if ((*it)->queue.size() >= kMaxQueued) {
          dropped_.Increment();
          continue;
        }
        (*it)->queue.push_back(last ? std::move(m) : std::make_unique<v1::SensorInput>(*m));
      }
    }
  }
  subs_cv_.notify_all();
}

grpc::Status SimServiceImpl::Sensors(grpc::ServerContext* ctx, const v1::SubscribeRequest*,
                                     grpc::ServerWriter<v1::SensorInput>* writer) {
  Subscriber me;
  {
    std::lock_guard<std::mutex> lock(subs_mu_);
    if (stop_) return {grpc::StatusCode::UNAVAILABLE, "the simulator is stopping"};
    subscribers_.push_back(&me);
  }
  std::uint64_t seq = 0;
  std::unique_ptr<v1::SensorInput> msg;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(subs_mu_);
      subs_cv_.wait_for(lock, std::chrono::milliseconds(200),
                        [&] { return stop_ || !me.queue.empty(); });
      if (stop_ || ctx->IsCancelled()) break;
      if (me.queue.empty()) continue;
      msg = std::move(me.queue.front());
      me.queue.pop_front();
    }
    v1::StreamHeader* h = msg->has_frame() ? msg->mutable_frame()->mutable_header()
                                           : msg->mutable_joint_state()->mutable_header();
    h->set_sequence(++seq);
    h->set_publish_time_unix_ns(clock_.UnixNs());
    if (!writer->Write(*msg)) break;
  }
  std::lock_guard<std::mutex> lock(subs_mu_);
  subscribers_.remove(&me);
  return grpc::Status::OK;
}

v1::ControllerState SimServiceImpl::StateLocked() const {
  v1::ControllerState s;
  s.set_source_time_unix_ns(epoch_unix_ns_ + sim_->now_ns());
  s.mutable_positions_rad_or_m()->Assign(sim_->joint_positions().begin(),
                                         sim_->joint_positions().end());
  s.mutable_velocities()->Assign(sim_->joint_velocities().begin(), sim_->joint_velocities().end());
  s.set_speed_override(sim_->speed_override());
  s.set_protective_stop(sim_->protective_stop());
  s.set_trajectory_done(sim_->trajectory_done());
  s.set_supervisor_timeout(sim_->supervisor_stop());
  s.set_supervisor_timeout_reason(supervisor_reason_);
  s.set_supervisor_deadline_ns(supervisor_deadline_ns_);
  s.set_last_command_age_ns(have_command_ ? clock_.MonotonicNs() - last_command_mono_ns_ : -1);
  s.set_last_command_source_time_unix_ns(last_source_ns_);
  s.set_last_command_receive_time_unix_ns(last_receive_ns_);
  return s;
}

std::int64_t SimServiceImpl::SourceNowLocked() const {
  const std::int64_t sim_now = epoch_unix_ns_ + sim_->now_ns();
  if (!started_) return sim_now;
  const double since = static_cast<double>(clock_.MonotonicNs() - pace_wall0_) * realtime_factor_;
  return std::max(sim_now, epoch_unix_ns_ + pace_sim0_ + static_cast<std::int64_t>(since));
}

void SimServiceImpl::CheckSupervisorLocked() {
  if (supervisor_deadline_ns_ <= 0 || !have_command_ || sim_->supervisor_stop()) return;
  const std::int64_t age = clock_.MonotonicNs() - last_command_mono_ns_;
  if (age <= supervisor_deadline_ns_) return;
  sim_->SetSupervisorStop(true);
  supervisor_reason_ =
      absl::StrFormat("no command for %.1f ms (deadline %.1f ms)", static_cast<double>(age) * 1e-6,
                      static_cast<double>(supervisor_deadline_ns_) * 1e-6);
  supervisor_timeouts_.Increment();
  rpc::Log("ilot-sim", "WARN", "supervisor stop: " + supervisor_reason_);
}

void SimServiceImpl::CommandLocked(const char* what) {
  CheckSupervisorLocked();  // a command after the deadline still counts the timeout it ends
  have_command_ = true;
  last_command_mono_ns_ = clock_.MonotonicNs();
  if (supervisor_deadline_ns_ > 0 && sim_->supervisor_stop()) {
    rpc::Log("ilot-sim", "INFO",
             absl::StrCat("supervisor stop (", supervisor_reason_, ") cleared by ", what));
    sim_->SetSupervisorStop(false);
    supervisor_reason_.clear();
  }
}

absl::Status SimServiceImpl::CheckSourceTimeLocked(std::int64_t source_ns,
                                                   std::int64_t* receive_ns) const {
  *receive_ns = SourceNowLocked();
  if (source_ns < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("source_time_unix_ns: ", source_ns, " is negative (0 = unknown)"));
  }
  if (source_ns > *receive_ns + kMaxSourceAheadNs) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "source_time_unix_ns: %d is %.3f s ahead of the controller's time base (%d); at most "
        "%.0f s allowed",
        source_ns, static_cast<double>(source_ns - *receive_ns) * 1e-9, *receive_ns,
        static_cast<double>(kMaxSourceAheadNs) * 1e-9));
  }
  return absl::OkStatus();
}

void SimServiceImpl::RecordLatencyLocked(std::int64_t source_ns, std::int64_t receive_ns) {
  last_source_ns_ = source_ns;
  last_receive_ns_ = receive_ns;
  if (source_ns > 0) {
    command_latency_.Observe(
        static_cast<double>(std::max<std::int64_t>(0, receive_ns - source_ns)) * 1e-9);
  }
}

grpc::Status SimServiceImpl::Controller::SetTrajectory(grpc::ServerContext*,
                                                       const v1::JointTrajectory* req,
                                                       v1::SetTrajectoryResponse* resp) {
  absl::StatusOr<scenario::JointTrajectory> t = FromProto(*req);
  if (!t.ok()) return rpc::ToGrpc(t.status());
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  std::int64_t receive_ns = 0;
  if (absl::Status st = sim_.CheckSourceTimeLocked(req->source_time_unix_ns(), &receive_ns);
      !st.ok()) {
    return rpc::ToGrpc(st);
  }
  if (absl::Status st = sim_.sim_->SetTrajectory(*std::move(t)); !st.ok()) return rpc::ToGrpc(st);
  sim_.CommandLocked("SetTrajectory");
  sim_.RecordLatencyLocked(req->source_time_unix_ns(), receive_ns);
  *resp->mutable_state() = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::Controller::SetSpeedOverride(grpc::ServerContext*,
                                                          const v1::SpeedOverrideRequest* req,
                                                          v1::ControllerState* resp) {
  if (!std::isfinite(req->factor())) {
    return {grpc::StatusCode::INVALID_ARGUMENT, "speed override must be finite"};
  }
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  std::int64_t receive_ns = 0;
  if (absl::Status st = sim_.CheckSourceTimeLocked(req->source_time_unix_ns(), &receive_ns);
      !st.ok()) {
    return rpc::ToGrpc(st);
  }
  sim_.sim_->SetSpeedOverride(req->factor());
  sim_.CommandLocked("SetSpeedOverride");
  sim_.RecordLatencyLocked(req->source_time_unix_ns(), receive_ns);
  *resp = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::Controller::ProtectiveStop(grpc::ServerContext* ctx,
                                                        const v1::ProtectiveStopRequest* req,
                                                        v1::ControllerState* resp) {
  // Only the roles allowed here (supervisor, ops) reach this; the check keeps the rule local to
  // the controller should the proto's list ever widen.
  const v1::Role caller = ctx != nullptr ? rpc::CallerRole(*ctx) : v1::ROLE_UNSPECIFIED;
  if (!req->engaged() && caller != v1::ROLE_OPS && caller != v1::ROLE_SUPERVISOR) {
    return {grpc::StatusCode::PERMISSION_DENIED,
            "only roles ops and supervisor may release a protective stop (caller: " +
                rpc::RoleName(caller) + ")"};
  }
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  sim_.sim_->SetProtectiveStop(req->engaged());
  sim_.CommandLocked("ProtectiveStop");
  rpc::Log("ilot-sim", "INFO",
           req->engaged() ? "protective stop engaged" : "protective stop released");
  *resp = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::Controller::Heartbeat(grpc::ServerContext*,
                                                   const v1::HeartbeatRequest* req,
                                                   v1::ControllerState* resp) {
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  sim_.CommandLocked(absl::StrCat("Heartbeat #", req != nullptr ? req->sequence() : 0).c_str());
  *resp = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::Controller::GetState(grpc::ServerContext*,
                                                  const v1::GetControllerStateRequest*,
                                                  v1::ControllerState* resp) {
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  sim_.CheckSupervisorLocked();
  *resp = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::GetTruth(grpc::ServerContext*, const v1::GetTruthRequest*,
                                      v1::TruthSnapshot* resp) {
  std::lock_guard<std::mutex> lock(sim_mu_);
  CheckSupervisorLocked();
  *resp = ToProto(sim_->Truth(), sim_->scenario(), epoch_unix_ns_);
  *resp->mutable_controller() = StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::InjectFault(grpc::ServerContext*, const v1::InjectFaultRequest* req,
                                         v1::InjectFaultResponse* resp) {
  const double s = req->silent_for_s();
  if (!std::isfinite(s) || s < 0 || s > kMaxSilenceS) {
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrFormat("silent_for_s: %g must be finite and in [0, %g] s", s, kMaxSilenceS)};
  }
  std::lock_guard<std::mutex> lock(sim_mu_);
  const auto& sensors = sim_->scenario().sensors;
  const auto it = std::find_if(sensors.begin(), sensors.end(),
                               [&](const auto& spec) { return spec.name == req->sensor(); });
  if (it == sensors.end()) {
    std::vector<std::string> names;
    for (const auto& spec : sensors) names.push_back(spec.name);
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("sensor: no sensor '", req->sensor(),
                         "' in the scenario (sensors: ", absl::StrJoin(names, ", "), ")")};
  }
  const std::int64_t until = sim_->now_ns() + static_cast<std::int64_t>(std::llround(s * 1e9));
  if (absl::Status st = sim_->SilenceSensor(static_cast<int>(it - sensors.begin()), until);
      !st.ok()) {
    return rpc::ToGrpc(st);
  }
  resp->set_silent_until_unix_ns(epoch_unix_ns_ + until);
  rpc::Log("ilot-sim", "INFO",
           absl::StrFormat("fault injected: sensor '%s' silent for %g s", req->sensor(), s));
  return grpc::Status::OK;
}

}  // namespace ilot::simsvc
