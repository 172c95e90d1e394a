// Follows a server stream of another service for as long as this process runs: opens it, hands
// every message to a callback, and when the stream ends or fails (the peer restarts, is not up
// yet, the network drops) opens it again after a backoff that doubles from `initial` to `max`
// and starts over once a message has arrived. One thread of its own; Close() cancels the stream
// and joins. The channel comes from MakeChannel (client.h), so credentials, limits and
// keepalive are the process's own.
//   auto stub = std::shared_ptr(v1::SimService::NewStub(rpc::MakeChannel(addr, *credentials)));
//   rpc::StreamFollower<v1::SensorInput> sensors(
//       "perception", "ilot-sim Sensors at " + addr,
//       [stub](grpc::ClientContext* ctx) { return stub->Sensors(ctx, {}); },
//       [&](const v1::SensorInput& in) { ... },         // on the follower's thread
//       [&](const grpc::Status& end) { ... });          // after each stream, before the backoff
#pragma once
#include <grpcpp/grpcpp.h>
#include <grpcpp/support/sync_stream.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "ilot/rpc/server.h"

namespace ilot::rpc {

template <class T>
class StreamFollower {
 public:
  using Open = std::function<std::unique_ptr<grpc::ClientReaderInterface<T>>(grpc::ClientContext*)>;
  using OnMessage = std::function<void(const T&)>;
  using OnEnd = std::function<void(const grpc::Status&)>;
  struct Backoff {
    std::chrono::milliseconds initial{100};
    std::chrono::milliseconds max{2000};
  };

  /// Starts following at once. `log_name` is the process's name in the logs, `what` names the
  /// stream in them. `on_message` and `on_end` (optional) run on the follower's thread.
  StreamFollower(std::string log_name, std::string what, Open open, OnMessage on_message,
                 OnEnd on_end = {}, Backoff backoff = {})
      : log_name_(std::move(log_name)),
        what_(std::move(what)),
        open_(std::move(open)),
        on_message_(std::move(on_message)),
        on_end_(std::move(on_end)),
        backoff_(backoff) {
    thread_ = std::thread([this] { Loop(); });
  }
  ~StreamFollower() { Close(); }
  StreamFollower(const StreamFollower&) = delete;
  StreamFollower& operator=(const StreamFollower&) = delete;

  /// Cancels the current stream, stops reconnecting and joins the thread (idempotent).
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
      if (ctx_) ctx_->TryCancel();
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  /// True while a stream is open and has delivered at least one message.
  [[nodiscard]] bool connected() const { return connected_.load(); }

 private:
  void Loop() {
    std::chrono::milliseconds delay = backoff_.initial;
    std::uint64_t failures = 0;  // streams in a row that ended before any message
    while (true) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (closed_) return;
        ctx_ = std::make_unique<grpc::ClientContext>();
      }
      std::unique_ptr<grpc::ClientReaderInterface<T>> reader = open_(ctx_.get());
      T msg;
      bool any = false;
      while (reader->Read(&msg)) {
        if (!any) {
          any = true;
          connected_.store(true);
          failures = 0;
          delay = backoff_.initial;
          Log(log_name_, "INFO", what_ + ": connected");
        }
        on_message_(msg);
      }
      connected_.store(false);
      const grpc::Status end = reader->Finish();
      if (on_end_) on_end_(end);
      std::unique_lock<std::mutex> lock(mu_);
      if (closed_) return;
      if (any || failures == 0 || (failures & (failures - 1)) == 0) {  // not every retry
        Log(log_name_, "WARN",
            what_ + ": stream ended (" + std::to_string(end.error_code()) + " " +
                end.error_message() + "); reconnecting in " + std::to_string(delay.count()) +
                " ms");
      }
      if (!any) ++failures;
      cv_.wait_for(lock, delay, [&] { return closed_; });
      delay = std::min(delay * 2, backoff_.max);
    }
  }

  const std::string log_name_, what_;
  const Open open_;
  const OnMessage on_message_;
  const OnEnd on_end_;
  const Backoff backoff_;
  std::mutex mu_;  // guards ctx_, closed_
  std::condition_variable cv_;
  std::unique_ptr<grpc::ClientContext> ctx_;
  bool closed_ = false;
  std::atomic<bool> connected_{false};
  std::thread thread_;
};

}  // namespace ilot::rpc
