// One source of time for every ilot service and library (as Envoy's TimeSource): monotonic time
// for durations, deadlines and pacing; unix (system) time for timestamps on the wire; and a
// sleep that a stop request ends early. Code takes a `const Clock&` (or `Clock&`) so that tests
// inject a SimulatedClock and drive time by hand; production code passes RealClock::Instance().
//
//   void Pace(const util::Clock& clock, std::stop_token stop) {
//     int64_t due = clock.MonotonicNs();
//     while (clock.SleepUntil(due += 10'000'000, stop)) Step();   // 100 Hz until stopped
//   }
//
// Units: nanoseconds in int64 (monotonic: from an arbitrary epoch; unix: from 1970-01-01 UTC).
// Threading: every member of both implementations is thread-safe.
#pragma once
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <set>
#include <stop_token>

namespace ilot::util {

class Clock {
 public:
  virtual ~Clock() = default;
  /// Monotonic time, ns: never decreases; use it for durations and deadlines.
  [[nodiscard]] virtual int64_t MonotonicNs() const = 0;
  /// Unix time, ns since 1970-01-01 UTC: for timestamps only (it may jump).
  [[nodiscard]] virtual int64_t UnixNs() const = 0;
  /// Blocks until MonotonicNs() >= `deadline_ns` or `stop` is requested. Returns true when the
  /// deadline was reached, false when stopped (checked first: a stopped token never sleeps).
  virtual bool SleepUntil(int64_t deadline_ns, std::stop_token stop) const = 0;
  /// SleepUntil(MonotonicNs() + duration_ns, stop).
  bool SleepFor(int64_t duration_ns, std::stop_token stop) const {
    return SleepUntil(MonotonicNs() + duration_ns, std::move(stop));
  }
  /// Milliseconds of monotonic time since `start_ns` (a MonotonicNs() value).
  [[nodiscard]] double MsSince(int64_t start_ns) const {
    return static_cast<double>(MonotonicNs() - start_ns) * 1e-6;
  }
};

/// std::chrono::steady_clock and system_clock.
class RealClock final : public Clock {
 public:
  /// The process-wide real clock (stateless; lives for the whole program).
  static RealClock& Instance();
  [[nodiscard]] int64_t MonotonicNs() const override;
  [[nodiscard]] int64_t UnixNs() const override;
  bool SleepUntil(int64_t deadline_ns, std::stop_token stop) const override;
};

/// Time that moves only when told to. Sleepers wake exactly when Advance/SetMonotonicNs reaches
/// their deadline (or on a stop request), never otherwise. Unix time moves with monotonic time
/// (a fixed offset) unless set apart with SetUnixNs.
///   SimulatedClock clock;                 // monotonic 0, unix 1e18 ns (2001-09-09)
///   std::thread t([&] { clock.SleepFor(5, {}); });
///   clock.WaitForSleepers(1);             // t is blocked now
///   clock.AdvanceNs(5);                   // t wakes
class SimulatedClock final : public Clock {
 public:
  explicit SimulatedClock(int64_t monotonic_ns = 0, int64_t unix_ns = 1'000'000'000'000'000'000);
  [[nodiscard]] int64_t MonotonicNs() const override;
  [[nodiscard]] int64_t UnixNs() const override;
  bool SleepUntil(int64_t deadline_ns, std::stop_token stop) const override;

  /// Moves both times forward by `ns` and wakes the sleepers whose deadline is reached.
  /// @pre ns >= 0 (a negative step is ignored: monotonic time never goes back).
  void AdvanceNs(int64_t ns);
  /// Sets monotonic time (unix time moves by the same step). @pre ns >= MonotonicNs() (an
  /// earlier value is ignored).
  void SetMonotonicNs(int64_t ns);
  /// Sets unix time alone (a wall-clock jump; monotonic time is unchanged).
  void SetUnixNs(int64_t ns);
  /// Threads blocked in SleepUntil on a deadline not reached yet (a sleeper whose deadline has
  /// passed is on its way out and no longer counts).
  [[nodiscard]] std::size_t sleepers() const;
  /// Blocks until at least `n` threads sleep on a deadline not reached yet, so that a test
  /// advances time knowing the thread under test waits on it (no timed wait). After AdvanceNs,
  /// WaitForSleepers(1) returns once the woken thread did its work and sleeps again.
  void WaitForSleepers(std::size_t n) const;
  /// The earliest deadline not reached yet among the sleepers, or -1 when there is none.
  [[nodiscard]] int64_t NextDeadlineNs() const;

 private:
  mutable std::mutex mu_;
  mutable std::condition_variable_any cv_;  // time moved, or the sleeper set changed
  int64_t monotonic_ns_;
  int64_t unix_offset_ns_;                          // unix = monotonic + offset
  [[nodiscard]] std::size_t WaitingLocked() const;  // mu_ held
  mutable std::multiset<int64_t> deadlines_;        // one entry per thread in SleepUntil
};

}  // namespace ilot::util
