#include "ilot/util/rate_limit.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace ilot::util {

absl::Status RateLimitConfig::Validate() const {
  if (!std::isfinite(rate_per_s) || rate_per_s <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("rate_per_s: must be positive and finite, got ", rate_per_s));
  }
  if (!std::isfinite(burst) || burst < 1) {
    return absl::InvalidArgumentError(absl::StrCat("burst: must be >= 1 and finite, got ", burst));
  }
  if (max_keys < 1) return absl::InvalidArgumentError("max_keys: must be >= 1");
  return absl::OkStatus();
}

KeyedRateLimiter::KeyedRateLimiter(RateLimitConfig config, const Clock& clock)
    : config_(config), valid_(config.Validate().ok()), clock_(clock) {}

double KeyedRateLimiter::Refilled(const Bucket& b, int64_t now_ns) const {
  const double dt_s = static_cast<double>(std::max<int64_t>(0, now_ns - b.at_ns)) * 1e-9;
  return std::min(config_.burst, b.tokens + dt_s * config_.rate_per_s);
}

void KeyedRateLimiter::EvictLocked(int64_t now_ns) {
  for (auto it = buckets_.begin(); it != buckets_.end();) {
    if (Refilled(it->second, now_ns) >= config_.burst) {
      lru_.erase(it->second.lru);
      it = buckets_.erase(it);
    } else {
      ++it;
    }
  }
  while (buckets_.size() >= config_.max_keys && !lru_.empty()) {
    buckets_.erase(lru_.back());
    lru_.pop_back();
  }
}

bool KeyedRateLimiter::TryAcquire(const std::string& key) {
  if (!valid_) return false;
  const int64_t now = clock_.MonotonicNs();
  std::lock_guard<std::mutex> lock(mu_);
  auto it = buckets_.find(key);
  if (it == buckets_.end()) {
    if (buckets_.size() >= config_.max_keys) EvictLocked(now);
    lru_.push_front(key);
    it = buckets_.emplace(key, Bucket{config_.burst, now, lru_.begin()}).first;
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.lru);
  }
  Bucket& b = it->second;
  b.tokens = Refilled(b, now);
  b.at_ns = std::max(b.at_ns, now);
  if (b.tokens < 1) return false;
  b.tokens -= 1;
  return true;
}

double KeyedRateLimiter::RetryAfterS(const std::string& key) const {
  if (!valid_) return 0;
  std::lock_guard<std::mutex> lock(mu_);
  auto it = buckets_.find(key);
  if (it == buckets_.end()) return 0;
  const double tokens = Refilled(it->second, clock_.MonotonicNs());
  return tokens >= 1 ? 0 : (1 - tokens) / config_.rate_per_s;
}

std::size_t KeyedRateLimiter::keys() const {
  std::lock_guard<std::mutex> lock(mu_);
  return buckets_.size();
}

}  // namespace ilot::util
