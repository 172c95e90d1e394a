// Shared by ilotctl's mission, risk and telemetry commands: a message as one line of JSON (proto
// field names, every field printed), SIGINT/SIGTERM ending a watch cleanly, gRPC failures as an
// exit code.
#pragma once
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <string>
#include <thread>

#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"

namespace ilot::ctl {

/// `m` as one line of JSON with proto field names and defaults printed.
inline std::string Json(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  o.always_print_primitive_fields = true;
  std::string out;
  if (!google::protobuf::util::MessageToJsonString(m, &out, o).ok()) out = "{}";
  return out;
}

/// Prints "<what>: <server>: <gRPC code name> <message>" on stderr and returns 1.
inline int RpcFailure(const std::string& what, const std::string& server, const grpc::Status& st) {
  static const char* const kCodes[] = {"OK",
                                       "CANCELLED",
                                       "UNKNOWN",
                                       "INVALID_ARGUMENT",
                                       "DEADLINE_EXCEEDED",
                                       "NOT_FOUND",
                                       "ALREADY_EXISTS",
                                       "PERMISSION_DENIED",
                                       "RESOURCE_EXHAUSTED",
                                       "FAILED_PRECONDITION",
                                       "ABORTED",
                                       "OUT_OF_RANGE",
                                       "UNIMPLEMENTED",
                                       "INTERNAL",
                                       "UNAVAILABLE",
                                       "DATA_LOSS",
                                       "UNAUTHENTICATED"};
  const int code = static_cast<int>(st.error_code());
  std::fprintf(stderr, "%s: %s: %s: %s\n", what.c_str(), server.c_str(),
               code >= 0 && code <= 16 ? kCodes[code] : "?", st.error_message().c_str());
  return 1;
}

inline volatile std::sig_atomic_t& Interrupted() {
  static volatile std::sig_atomic_t flag = 0;
  return flag;
}

/// While alive, SIGINT / SIGTERM cancel `ctx` (the handler only sets a flag; a thread of the guard
/// polls it and calls TryCancel, which is not async-signal-safe), so a watch ends cleanly.
class WatchGuard {
 public:
  explicit WatchGuard(grpc::ClientContext* ctx) : ctx_(ctx) {
    struct sigaction sa {};
    sa.sa_handler = [](int) { Interrupted() = 1; };
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
    thread_ = std::thread([this] {
      while (!done_.load()) {
        if (Interrupted()) {
          ctx_->TryCancel();
          return;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
  }
  ~WatchGuard() {
    done_ = true;
    thread_.join();
  }
  [[nodiscard]] bool interrupted() const { return Interrupted() != 0; }

 private:
  grpc::ClientContext* ctx_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace ilot::ctl
