#include "sim_service.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/security.h"
#include "ilot/rpc/server.h"
#include "sim_convert.h"

namespace ilot::simsvc {

absl::StatusOr<std::unique_ptr<SimServiceImpl>> SimServiceImpl::Create(
    std::unique_ptr<scenario::CellSimulator> sim, double realtime_factor,
    prometheus::Registry& registry, const util::Clock& clock) {
  if (sim == nullptr) return absl::InvalidArgumentError("sim service: no simulator");
  if (!std::isfinite(realtime_factor) || realtime_factor <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("sim service: realtime_factor must be finite and > 0, got ", realtime_factor));
  }
  return std::unique_ptr<SimServiceImpl>(
      new SimServiceImpl(std::move(sim), realtime_factor, registry, clock));
}

SimServiceImpl::SimServiceImpl(std::unique_ptr<scenario::CellSimulator> sim, double realtime_factor,
                               prometheus::Registry& registry, const util::Clock& clock)
    : sim_(std::move(sim)),
      realtime_factor_(realtime_factor),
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
                    .Add({})) {}

SimServiceImpl::~SimServiceImpl() { Close(); }

void SimServiceImpl::Start() {
  epoch_unix_ns_ = clock_.UnixNs() - sim_->now_ns();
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
  std::int64_t wall0 = clock_.MonotonicNs();
  std::int64_t sim0 = sim_->now_ns();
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
    }
    std::vector<sensors::SensorBundle> bundles;
    {
      std::lock_guard<std::mutex> lock(sim_mu_);
      bundles = sim_->Step(static_cast<double>(kStepNs) * 1e-9);
      sim_ns = sim_->now_ns();
    }
    std::vector<std::shared_ptr<const v1::SensorInput>> out;
    for (const sensors::SensorBundle& b : bundles) {
      if (b.joints) {
        auto m = std::make_shared<v1::SensorInput>();
        *m->mutable_joint_state() = ToProto(*b.joints, epoch_unix_ns_);
        published_.Add({{"kind", "joint_state"}}).Increment();
        out.push_back(std::move(m));
      }
      for (const sensors::SensorFrame& f : b.frames) {
        auto m = std::make_shared<v1::SensorInput>();
        *m->mutable_frame() = ToProto(f, sim_->scenario(), epoch_unix_ns_);
        published_.Add({{"kind", sensors::ToString(f.kind)}}).Increment();
        out.push_back(std::move(m));
      }
    }
    Fanout(std::move(out));
  }
}

void SimServiceImpl::Fanout(std::vector<std::shared_ptr<const v1::SensorInput>> messages) {
  if (messages.empty()) return;
  {
    std::lock_guard<std::mutex> lock(subs_mu_);
    for (Subscriber* s : subscribers_) {
      for (const auto& m : messages) {
        if (s->queue.size() >= kMaxQueued) {
          dropped_.Increment();
          continue;
        }
        s->queue.push_back(m);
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
  v1::SensorInput msg;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(subs_mu_);
      subs_cv_.wait_for(lock, std::chrono::milliseconds(200),
                        [&] { return stop_ || !me.queue.empty(); });
      if (stop_ || ctx->IsCancelled()) break;
      if (me.queue.empty()) continue;
      msg = *me.queue.front();  // a copy: the header's sequence is per stream
      me.queue.pop_front();
    }
    v1::StreamHeader* h = msg.has_frame() ? msg.mutable_frame()->mutable_header()
                                          : msg.mutable_joint_state()->mutable_header();
    h->set_sequence(++seq);
    h->set_publish_time_unix_ns(clock_.UnixNs());
    if (!writer->Write(msg)) break;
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
  return s;
}

grpc::Status SimServiceImpl::Controller::SetTrajectory(grpc::ServerContext*,
                                                       const v1::JointTrajectory* req,
                                                       v1::SetTrajectoryResponse* resp) {
  absl::StatusOr<scenario::JointTrajectory> t = FromProto(*req);
  if (!t.ok()) return rpc::ToGrpc(t.status());
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  if (absl::Status st = sim_.sim_->SetTrajectory(*std::move(t)); !st.ok()) return rpc::ToGrpc(st);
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
  sim_.sim_->SetSpeedOverride(req->factor());
  *resp = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::Controller::ProtectiveStop(grpc::ServerContext* ctx,
                                                        const v1::ProtectiveStopRequest* req,
                                                        v1::ControllerState* resp) {
  // Anyone allowed here may stop the robot; only an operator may let it move again.
  const v1::Role caller = ctx != nullptr ? rpc::CallerRole(*ctx) : v1::ROLE_UNSPECIFIED;
  if (!req->engaged() && caller != v1::ROLE_OPS) {
    return {grpc::StatusCode::PERMISSION_DENIED,
            "only role ops may release a protective stop (caller: " + rpc::RoleName(caller) + ")"};
  }
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  sim_.sim_->SetProtectiveStop(req->engaged());
  rpc::Log("ilot-sim", "INFO",
           req->engaged() ? "protective stop engaged" : "protective stop released");
  *resp = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::Controller::GetState(grpc::ServerContext*,
                                                  const v1::GetControllerStateRequest*,
                                                  v1::ControllerState* resp) {
  std::lock_guard<std::mutex> lock(sim_.sim_mu_);
  *resp = sim_.StateLocked();
  return grpc::Status::OK;
}

grpc::Status SimServiceImpl::GetTruth(grpc::ServerContext*, const v1::GetTruthRequest*,
                                      v1::TruthSnapshot* resp) {
  std::lock_guard<std::mutex> lock(sim_mu_);
  *resp = ToProto(sim_->Truth(), sim_->scenario(), epoch_unix_ns_);
  *resp->mutable_controller() = StateLocked();
  return grpc::Status::OK;
}

}  // namespace ilot::simsvc
