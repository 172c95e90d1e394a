// A server stream of the latest value: every subscriber holds at most one pending value, so a
// slow reader skips values instead of queueing them (C-space updates, trajectories, people:
// each message is a complete state).
//   LatestStream<v1::Trajectory> trajectories_;
//   trajectories_.Publish(t);                                   // any thread
//   auto sub = trajectories_.Subscribe(first);                  // under the lock Publish runs
//   under return trajectories_.Serve(ctx, writer, std::move(sub));    // without it
// Lock order: a caller's own lock, then the stream's; Serve takes only the stream's.
#pragma once
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <list>
#include <memory>
#include <mutex>
#include <optional>

namespace ilot::rpc {

template <class T>
class LatestStream {
 public:
  class Subscription {
   public:
    ~Subscription() {
      std::lock_guard<std::mutex> lock(stream_->mu_);
      stream_->subs_.remove(this);
    }
    Subscription(const Subscription&) = delete;
    Subscription& operator=(const Subscription&) = delete;

   private:
    friend class LatestStream;
    explicit Subscription(LatestStream* stream) : stream_(stream) {}
    LatestStream* stream_;
    std::optional<T> latest_;  // guarded by stream_->mu_
  };

  /// Hands `value` to every subscriber, replacing a value it has not written yet.
  void Publish(const T& value) {
    std::lock_guard<std::mutex> lock(mu_);
    for (Subscription* s : subs_) s->latest_ = value;
    cv_.notify_all();
  }

  /// Registers a subscriber whose first message is `first` (if any). Call it under the lock
  /// that orders your Publish calls, so that no value falls between `first` and registration.
  std::unique_ptr<Subscription> Subscribe(std::optional<T> first = std::nullopt) {
    std::unique_ptr<Subscription> s(new Subscription(this));
    std::lock_guard<std::mutex> lock(mu_);
    s->latest_ = std::move(first);
    subs_.push_back(s.get());
    return s;
  }

  /// Writes the subscriber's values until the client cancels, a write fails or Close().
  grpc::Status Serve(grpc::ServerContext* ctx, grpc::ServerWriter<T>* writer,
                     std::unique_ptr<Subscription> sub) {
    while (true) {
      T value;
      {
        std::unique_lock<std::mutex> lock(mu_);
        // Bounded waits: a cancelled client is noticed within 200 ms.
        cv_.wait_for(lock, std::chrono::milliseconds(200),
                     [&] { return sub->latest_.has_value() || closed_; });
        if (closed_ || ctx->IsCancelled()) break;
        if (!sub->latest_) continue;
        value = std::move(*sub->latest_);
        sub->latest_.reset();
      }
      if (!writer->Write(value)) break;
    }
    return grpc::Status::OK;
  }

  /// Ends every Serve call (shutdown); later Serve calls return at once.
  void Close() {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::list<Subscription*> subs_;
  bool closed_ = false;
};

}  // namespace ilot::rpc
