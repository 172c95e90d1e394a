#include "ilot/util/rate_limit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ilot/util/clock.h"

namespace ilot::util {
namespace {

constexpr int64_t kMsNs = 1'000'000;

TEST(KeyedRateLimiter, BurstThenSustainedRate) {
  SimulatedClock clock;
  KeyedRateLimiter dut({.rate_per_s = 2, .burst = 5}, clock);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(dut.TryAcquire("mes")) << i;
  EXPECT_FALSE(dut.TryAcquire("mes"));
  EXPECT_NEAR(dut.RetryAfterS("mes"), 0.5, 1e-9);
  clock.AdvanceNs(499 * kMsNs);
  EXPECT_FALSE(dut.TryAcquire("mes"));  // 0.998 of a token
  clock.AdvanceNs(1 * kMsNs);
  EXPECT_TRUE(dut.TryAcquire("mes"));
  EXPECT_FALSE(dut.TryAcquire("mes"));
  // A long pause refills to the burst, never beyond.
  clock.AdvanceNs(3600'000 * kMsNs);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(dut.TryAcquire("mes")) << i;
  EXPECT_FALSE(dut.TryAcquire("mes"));
}

TEST(KeyedRateLimiter, CallersHaveTheirOwnBuckets) {
  SimulatedClock clock;
  KeyedRateLimiter dut({.rate_per_s = 1, .burst = 2}, clock);
  EXPECT_TRUE(dut.TryAcquire("a"));
  EXPECT_TRUE(dut.TryAcquire("a"));
  EXPECT_FALSE(dut.TryAcquire("a"));
  EXPECT_TRUE(dut.TryAcquire("b"));  // a's flood does not starve b
  EXPECT_TRUE(dut.TryAcquire("b"));
  EXPECT_FALSE(dut.TryAcquire("b"));
  EXPECT_EQ(dut.RetryAfterS("unknown"), 0.0);
  EXPECT_EQ(dut.keys(), 2u);
}

TEST(KeyedRateLimiter, SustainedRateOverManySteps) {
  SimulatedClock clock;
  KeyedRateLimiter dut({.rate_per_s = 10, .burst = 1}, clock);
  int granted = 0;
  for (int i = 0; i < 10'000; ++i) {  // 10 s in 1 ms steps
    granted += dut.TryAcquire("x") ? 1 : 0;
    clock.AdvanceNs(kMsNs);
  }
  EXPECT_GE(granted, 100);
  EXPECT_LE(granted, 101);  // 1 at once + 10/s
}

TEST(KeyedRateLimiter, KeyTableIsBounded) {
  SimulatedClock clock;
  KeyedRateLimiter dut({.rate_per_s = 1, .burst = 1, .max_keys = 3}, clock);
  for (int i = 0; i < 1000; ++i) dut.TryAcquire("k" + std::to_string(i));
  EXPECT_LE(dut.keys(), 3u);
  // The most recent callers keep their (drained) buckets: no free burst by crowding.
  EXPECT_FALSE(dut.TryAcquire("k999"));
  // Refilled buckets go first: after 1 s everyone is full and evictable.
  clock.AdvanceNs(1000 * kMsNs);
  EXPECT_TRUE(dut.TryAcquire("new"));
  EXPECT_LE(dut.keys(), 3u);
}

TEST(RateLimitConfig, RejectsValuesOutOfRange) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(RateLimitConfig{}.Validate().ok());
  for (double r : {0.0, -1.0, nan, inf}) {
    auto st = RateLimitConfig{.rate_per_s = r}.Validate();
    EXPECT_TRUE(absl::IsInvalidArgument(st)) << r;
    EXPECT_NE(st.message().find("rate_per_s"), absl::string_view::npos);
  }
  for (double b : {0.0, 0.5, nan, inf}) {
    auto st = RateLimitConfig{.burst = b}.Validate();
    EXPECT_NE(st.message().find("burst"), absl::string_view::npos) << b;
  }
  EXPECT_FALSE(RateLimitConfig{.max_keys = 0}.Validate().ok());
  SimulatedClock clock;
  KeyedRateLimiter closed({.rate_per_s = nan}, clock);
  EXPECT_FALSE(closed.TryAcquire("a"));  // an invalid config allows nothing
}

}  // namespace
}  // namespace ilot::util
