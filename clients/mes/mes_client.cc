#include "ilot/mes/mes_client.h"

#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace ilot::mes {
namespace {

absl::Status ToAbsl(const grpc::Status& s) {
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

bool Retryable(grpc::StatusCode c) {
  return c == grpc::StatusCode::UNAVAILABLE || c == grpc::StatusCode::DEADLINE_EXCEEDED ||
         c == grpc::StatusCode::CANCELLED || c == grpc::StatusCode::OK;
}

bool Stopped(const std::atomic<bool>* stop) { return stop != nullptr && stop->load(); }

void SleepUnlessStopped(std::chrono::milliseconds d, const std::atomic<bool>* stop) {
  const auto until = std::chrono::steady_clock::now() + d;
  while (!Stopped(stop) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

bool IsFinal(v1::MissionState s) {
  return s == v1::MISSION_STATE_COMPLETED || s == v1::MISSION_STATE_ABORTED ||
         s == v1::MISSION_STATE_CANCELLED;
}

MesClient::MesClient(std::shared_ptr<grpc::Channel> channel, ClientOptions options)
    : stub_(v1::MissionService::NewStub(std::move(channel))), options_(options) {}

absl::StatusOr<v1::SubmitMissionResponse> MesClient::Submit(v1::SubmitMissionRequest req) {
  if (req.idempotency_key().empty()) {
    std::random_device rd;  // a key unique per logical request (not a simulation: no seed)
    req.set_idempotency_key(absl::StrFormat("mes-%08x%08x", rd(), rd()));
  }
  grpc::Status last;
  for (int attempt = 0; attempt < std::max(1, options_.submit_attempts); ++attempt) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + options_.call_timeout);
    v1::SubmitMissionResponse resp;
    last = stub_->Submit(&ctx, req, &resp);
    if (last.ok()) return resp;
    if (last.error_code() != grpc::StatusCode::UNAVAILABLE &&
        last.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED) {
      break;
    }
    std::this_thread::sleep_for(options_.retry_backoff);
  }
  return ToAbsl(last);
}

absl::StatusOr<v1::Mission> MesClient::Get(uint64_t id) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + options_.call_timeout);
  v1::GetMissionRequest req;
  req.set_id(id);
  v1::Mission m;
  const grpc::Status st = stub_->Get(&ctx, req, &m);
  if (!st.ok()) return ToAbsl(st);
  return m;
}

absl::StatusOr<v1::Mission> MesClient::Cancel(uint64_t id, const std::string& reason) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + options_.call_timeout);
  v1::CancelMissionRequest req;
  req.set_id(id);
  req.set_reason(reason);
  v1::Mission m;
  const grpc::Status st = stub_->Cancel(&ctx, req, &m);
  if (!st.ok()) return ToAbsl(st);
  return m;
}

absl::StatusOr<uint64_t> MesClient::FollowEvents(
    uint64_t after_sequence, uint64_t mission_id,
    const std::function<bool(const v1::MissionEvent&)>& on_event, const std::atomic<bool>* stop) {
  uint64_t last = after_sequence;
  bool first = true;
  while (!Stopped(stop)) {
    if (!first) ++event_reconnects_;
    first = false;
    grpc::ClientContext ctx;
    ctx.set_wait_for_ready(true);  // a restarting service: wait for it rather than fail fast
    v1::WatchMissionsRequest req;
    req.set_after_sequence(last);
    req.set_mission_id(mission_id);
    std::atomic<bool> done{false};
    // A watchdog cancels the stream when `stop` is set (Read blocks otherwise).
    std::thread canceller([&] {
      while (!done && !Stopped(stop)) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      ctx.TryCancel();
    });
    auto reader = stub_->Watch(&ctx, req);
    v1::MissionEvent e;
    bool keep = true;
    while (keep && reader->Read(&e)) {
      if (e.header().sequence() <= last) continue;  // never twice (the server guarantees it too)
      last = e.header().sequence();
      keep = on_event(e);
    }
    done = true;
    if (!keep) ctx.TryCancel();
    const grpc::Status st = reader->Finish();
    canceller.join();
    if (!keep) return last;
    if (!Retryable(st.error_code())) return ToAbsl(st);
    if (options_.on_reconnect) {
      options_.on_reconnect(absl::StrCat("Watch ended (", st.error_code(), " ", st.error_message(),
                                         "); again after sequence ", last));
    }
    SleepUnlessStopped(options_.retry_backoff, stop);
  }
  return last;
}

absl::Status MesClient::FollowTelemetry(
    const std::function<bool(const v1::CellTelemetry&)>& on_sample, const std::atomic<bool>* stop) {
  bool first = true;
  while (!Stopped(stop)) {
    if (!first) ++telemetry_reconnects_;
    first = false;
    grpc::ClientContext ctx;
    ctx.set_wait_for_ready(true);
    std::atomic<bool> done{false};
    std::thread canceller([&] {
      while (!done && !Stopped(stop)) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      ctx.TryCancel();
    });
    auto reader = stub_->Telemetry(&ctx, {});
    v1::CellTelemetry t;
    bool keep = true;
    while (keep && reader->Read(&t)) keep = on_sample(t);
    done = true;
    if (!keep) ctx.TryCancel();
    const grpc::Status st = reader->Finish();
    canceller.join();
    if (!keep) return absl::OkStatus();
    if (!Retryable(st.error_code())) return ToAbsl(st);
    if (options_.on_reconnect) {
      options_.on_reconnect(
          absl::StrCat("Telemetry ended (", st.error_code(), " ", st.error_message(), ")"));
    }
    SleepUnlessStopped(options_.retry_backoff, stop);
  }
  return absl::OkStatus();
}

}  // namespace ilot::mes
