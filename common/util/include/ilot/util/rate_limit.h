// A token bucket per caller (as Envoy's local rate limit, keyed): each key may take `burst`
// requests at once and `rate_per_s` a second after that. Time comes from the injected clock, so
// tests drive it with a SimulatedClock.
//   util::KeyedRateLimiter limit({.rate_per_s = 2, .burst = 20}, clock);
//   if (!limit.TryAcquire(caller)) return RESOURCE_EXHAUSTED;
// Memory is bounded: at most `max_keys` buckets are kept; when a new key arrives and the table
// is full, buckets that have refilled completely (they carry no state a fresh bucket would not)
// are dropped first, then the least recently used one. Threading: every member is thread-safe.
#pragma once
#include <cstddef>
#include <cstdint>
#include <list>
#include <mutex>
#include <string>
#include <unordered_map>

#include "absl/status/status.h"
#include "ilot/util/clock.h"

namespace ilot::util {

struct RateLimitConfig {
  /// Tokens added a second (requests a second sustained); > 0, finite.
  double rate_per_s = 2.0;
  /// Bucket size (requests allowed at once); >= 1, finite.
  double burst = 20.0;
  /// Buckets kept at most (distinct callers tracked); >= 1.
  std::size_t max_keys = 4096;
  /// InvalidArgument naming the field when a value is out of range.
  [[nodiscard]] absl::Status Validate() const;
};

class KeyedRateLimiter {
 public:
  /// @pre config.Validate().ok() (checked: an invalid config allows nothing).
  KeyedRateLimiter(RateLimitConfig config, const Clock& clock);
  /// Takes one token of `key`'s bucket; false (nothing taken) when it is empty.
  bool TryAcquire(const std::string& key);
  /// Seconds until `key` has a token again (0 when it has one now).
  [[nodiscard]] double RetryAfterS(const std::string& key) const;
  /// Buckets currently kept.
  [[nodiscard]] std::size_t keys() const;
  [[nodiscard]] const RateLimitConfig& config() const { return config_; }

 private:
  struct Bucket {
    double tokens = 0;
    int64_t at_ns = 0;  // monotonic time `tokens` was computed at
    std::list<std::string>::iterator lru;
  };
  double Refilled(const Bucket& b, int64_t now_ns) const;
  void EvictLocked(int64_t now_ns);

  const RateLimitConfig config_;
  const bool valid_;
  const Clock& clock_;
  mutable std::mutex mu_;
  std::unordered_map<std::string, Bucket> buckets_;  // mu_
  std::list<std::string> lru_;                       // mu_: most recent first
};

}  // namespace ilot::util
