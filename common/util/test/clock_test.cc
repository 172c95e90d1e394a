#include "ilot/util/clock.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

namespace ilot::util {
namespace {

constexpr int64_t kHourNs = 3'600'000'000'000;

TEST(RealClock, MonotonicNeverDecreasesAndUnixIsTheSystemClock) {
  const Clock& dut = RealClock::Instance();
  int64_t last = dut.MonotonicNs();
  for (int i = 0; i < 1000; ++i) {
    const int64_t now = dut.MonotonicNs();
    ASSERT_GE(now, last);
    last = now;
  }
  const int64_t system = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  EXPECT_LT(std::abs(dut.UnixNs() - system), 60 * 1'000'000'000LL);
  EXPECT_GE(dut.MsSince(dut.MonotonicNs()), 0.0);
}

TEST(RealClock, SleepEndsAtThePastDeadlineOrOnStop) {
  const Clock& dut = RealClock::Instance();
  EXPECT_TRUE(dut.SleepUntil(dut.MonotonicNs() - 1, {}));
  EXPECT_TRUE(dut.SleepFor(0, {}));
  std::stop_source stopped;
  stopped.request_stop();
  EXPECT_FALSE(dut.SleepUntil(dut.MonotonicNs() + kHourNs, stopped.get_token()));
  // A stop request from another thread ends an hour-long sleep (the test would time out else).
  std::stop_source stop;
  std::atomic<int> result{-1};
  std::thread sleeper([&] { result = dut.SleepFor(kHourNs, stop.get_token()) ? 1 : 0; });
  stop.request_stop();
  sleeper.join();
  EXPECT_EQ(result.load(), 0);
}

TEST(SimulatedClock, TimeMovesOnlyWhenTold) {
  SimulatedClock dut(5, 1000);
  EXPECT_EQ(dut.MonotonicNs(), 5);
  EXPECT_EQ(dut.UnixNs(), 1000);
  dut.AdvanceNs(10);
  EXPECT_EQ(dut.MonotonicNs(), 15);
  EXPECT_EQ(dut.UnixNs(), 1010);
  dut.AdvanceNs(-3);  // ignored: monotonic time never goes back
  dut.SetMonotonicNs(1);
  EXPECT_EQ(dut.MonotonicNs(), 15);
  dut.SetMonotonicNs(20);
  EXPECT_EQ(dut.MonotonicNs(), 20);
  EXPECT_EQ(dut.UnixNs(), 1015);
  dut.SetUnixNs(7);  // a wall-clock jump back leaves monotonic time alone
  EXPECT_EQ(dut.UnixNs(), 7);
  EXPECT_EQ(dut.MonotonicNs(), 20);
  dut.AdvanceNs(3);
  EXPECT_EQ(dut.UnixNs(), 10);
  EXPECT_DOUBLE_EQ(dut.MsSince(23 - 3'000'000), 3.0);  // 3 ms ago
  EXPECT_EQ(SimulatedClock().UnixNs(), 1'000'000'000'000'000'000);
}

TEST(SimulatedClock, SleepersWakeExactlyAtTheirDeadline) {
  SimulatedClock dut;
  EXPECT_EQ(dut.NextDeadlineNs(), -1);
  EXPECT_TRUE(dut.SleepUntil(0, {}));  // already reached: no blocking
  std::atomic<bool> late_woke{false};
  bool early_result = false, late_result = false;
  std::thread late([&] {
    late_result = dut.SleepUntil(100, {});
    late_woke = true;
  });
  std::thread early([&] { early_result = dut.SleepFor(50, {}); });
  dut.WaitForSleepers(2);
  EXPECT_EQ(dut.sleepers(), 2U);
  EXPECT_EQ(dut.NextDeadlineNs(), 50);
  dut.AdvanceNs(49);
  EXPECT_EQ(dut.sleepers(), 2U);
  dut.AdvanceNs(1);
  EXPECT_EQ(dut.sleepers(), 1U);  // the early one's deadline is reached: it no longer waits
  early.join();
  EXPECT_TRUE(early_result);
  EXPECT_EQ(dut.NextDeadlineNs(), 100);
  EXPECT_FALSE(late_woke.load());
  dut.SetMonotonicNs(100);
  late.join();
  EXPECT_TRUE(late_result);
  EXPECT_EQ(dut.sleepers(), 0U);
  EXPECT_EQ(dut.MonotonicNs(), 100);
}

TEST(SimulatedClock, StopEndsASleepWithoutMovingTime) {
  SimulatedClock dut;
  std::stop_source stopped;
  stopped.request_stop();
  EXPECT_FALSE(dut.SleepUntil(10, stopped.get_token()));
  EXPECT_EQ(dut.sleepers(), 0U);
  std::stop_source stop;
  std::atomic<int> result{-1};
  std::thread sleeper([&] { result = dut.SleepFor(kHourNs, stop.get_token()) ? 1 : 0; });
  dut.WaitForSleepers(1);
  stop.request_stop();
  sleeper.join();
  EXPECT_EQ(result.load(), 0);
  EXPECT_EQ(dut.MonotonicNs(), 0);
  EXPECT_EQ(dut.sleepers(), 0U);
}

}  // namespace
}  // namespace ilot::util
