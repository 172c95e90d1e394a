// A small C++ client of the mission service for an MES (it knows only the protos): submits with
// an idempotency key so that a retried Submit never makes a second mission, and follows the
// cell's events through reconnects with after_sequence, so that none is missed or seen twice.
//   auto channel = ilot::rpc::MakeChannel("127.0.0.1:50067", *credentials);   // role mes
//   ilot::mes::MesClient mes(channel);
//   auto m = mes.Submit(request);                    // retried on UNAVAILABLE, same key
//   mes.FollowEvents(0, m->id(), [](const v1::MissionEvent& e) { ...; return !final; });
// Threading: one client may be used from several threads; each call has its own deadline.
#pragma once
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "ilot/v1/mission.grpc.pb.h"

namespace ilot::mes {

struct ClientOptions {
  std::chrono::milliseconds call_timeout{5000};
  /// Submit: attempts while the service is UNAVAILABLE (restarting), with the same key.
  int submit_attempts = 10;
  std::chrono::milliseconds retry_backoff{300};
  /// Told why a stream is opened again (optional; e.g. print it to stderr).
  std::function<void(const std::string&)> on_reconnect;
};

class MesClient {
 public:
  explicit MesClient(std::shared_ptr<grpc::Channel> channel, ClientOptions options = {});

  /// Submits `req`; without an idempotency key, one is made ("mes-<random>") and kept over the
  /// retries. The mission created (or the one the key already made).
  absl::StatusOr<v1::SubmitMissionResponse> Submit(v1::SubmitMissionRequest req);
  absl::StatusOr<v1::Mission> Get(uint64_t id);
  absl::StatusOr<v1::Mission> Cancel(uint64_t id, const std::string& reason);

  /// Follows Watch from `after_sequence` (0: every stored event), of `mission_id` only unless 0,
  /// reconnecting with the last sequence received whenever the stream ends; `on_event` returns
  /// false to stop. Stops too when `stop` becomes true (checked between messages and retries;
  /// at the latest 1 s later). Returns the last sequence received. FailedPrecondition-like
  /// errors of the service (OUT_OF_RANGE, PERMISSION_DENIED, INVALID_ARGUMENT) end it.
  absl::StatusOr<uint64_t> FollowEvents(
      uint64_t after_sequence, uint64_t mission_id,
      const std::function<bool(const v1::MissionEvent&)>& on_event,
      const std::atomic<bool>* stop = nullptr);
  /// Follows Telemetry (reconnecting) until `on_sample` returns false or `stop`.
  absl::Status FollowTelemetry(const std::function<bool(const v1::CellTelemetry&)>& on_sample,
                               const std::atomic<bool>* stop = nullptr);
  /// Streams opened again by FollowEvents / FollowTelemetry so far (after the first).
  [[nodiscard]] int event_reconnects() const { return event_reconnects_.load(); }
  [[nodiscard]] int telemetry_reconnects() const { return telemetry_reconnects_.load(); }

 private:
  std::unique_ptr<v1::MissionService::Stub> stub_;
  ClientOptions options_;
  std::atomic<int> event_reconnects_{0}, telemetry_reconnects_{0};
};

/// True for a mission state that does not change any more.
bool IsFinal(v1::MissionState s);

}  // namespace ilot::mes
