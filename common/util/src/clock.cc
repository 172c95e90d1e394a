#include "ilot/util/clock.h"

#include <chrono>
#include <iterator>

namespace ilot::util {
namespace {

template <class C>
int64_t NsOf(typename C::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

}  // namespace

RealClock& RealClock::Instance() {
  static RealClock clock;
  return clock;
}

int64_t RealClock::MonotonicNs() const {
  return NsOf<std::chrono::steady_clock>(std::chrono::steady_clock::now());
}

int64_t RealClock::UnixNs() const {
  return NsOf<std::chrono::system_clock>(std::chrono::system_clock::now());
}

bool RealClock::SleepUntil(int64_t deadline_ns, std::stop_token stop) const {
  const std::chrono::steady_clock::time_point due{std::chrono::nanoseconds(deadline_ns)};
  std::mutex mu;
  std::condition_variable_any cv;
  std::unique_lock<std::mutex> lock(mu);
  // Only a stop request notifies cv: the predicate is true exactly then.
  return !cv.wait_until(lock, stop, due, [] { return false; }) && !stop.stop_requested();
}

SimulatedClock::SimulatedClock(int64_t monotonic_ns, int64_t unix_ns)
    : monotonic_ns_(monotonic_ns), unix_offset_ns_(unix_ns - monotonic_ns) {}

int64_t SimulatedClock::MonotonicNs() const {
  std::lock_guard<std::mutex> lock(mu_);
  return monotonic_ns_;
}

int64_t SimulatedClock::UnixNs() const {
  std::lock_guard<std::mutex> lock(mu_);
  return monotonic_ns_ + unix_offset_ns_;
}

bool SimulatedClock::SleepUntil(int64_t deadline_ns, std::stop_token stop) const {
  std::unique_lock<std::mutex> lock(mu_);
  if (stop.stop_requested()) return false;
  if (monotonic_ns_ >= deadline_ns) return true;
  const auto it = deadlines_.insert(deadline_ns);
  cv_.notify_all();  // WaitForSleepers
  const bool reached = cv_.wait(lock, stop, [&] { return monotonic_ns_ >= deadline_ns; });
  deadlines_.erase(it);
  cv_.notify_all();
  return reached;
}

void SimulatedClock::AdvanceNs(int64_t ns) {
  if (ns <= 0) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    monotonic_ns_ += ns;
  }
  cv_.notify_all();
}

void SimulatedClock::SetMonotonicNs(int64_t ns) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (ns <= monotonic_ns_) return;
    monotonic_ns_ = ns;
  }
  cv_.notify_all();
}

void SimulatedClock::SetUnixNs(int64_t ns) {
  std::lock_guard<std::mutex> lock(mu_);
  unix_offset_ns_ = ns - monotonic_ns_;
}

std::size_t SimulatedClock::WaitingLocked() const {
  return static_cast<std::size_t>(
      std::distance(deadlines_.upper_bound(monotonic_ns_), deadlines_.end()));
}

std::size_t SimulatedClock::sleepers() const {
  std::lock_guard<std::mutex> lock(mu_);
  return WaitingLocked();
}

void SimulatedClock::WaitForSleepers(std::size_t n) const {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return WaitingLocked() >= n; });
}

int64_t SimulatedClock::NextDeadlineNs() const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = deadlines_.upper_bound(monotonic_ns_);
  return it == deadlines_.end() ? -1 : *it;
}

}  // namespace ilot::util
