#include "ilot/risk/watchdog.h"

#include <gtest/gtest.h>

#include <limits>

namespace ilot::risk {
namespace {

TEST(Watchdogs, StaleExactlyAfterTheDeadline) {
  Watchdogs w;
  const int a = *w.Add("sensor:tof", 200);
  const int b = *w.Add("grid", 100);
  EXPECT_TRUE(w.Stale(a, 0));  // never arrived
  EXPECT_EQ(w.Age(a, 0), std::numeric_limits<int64_t>::max());
  ASSERT_TRUE(w.Feed(a, 1000, 1000).ok());
  ASSERT_TRUE(w.Feed(b, 1000, 1000).ok());
  EXPECT_FALSE(w.Stale(a, 1200));
  EXPECT_TRUE(w.Stale(a, 1201));
  EXPECT_FALSE(w.Stale(b, 1100));
  EXPECT_EQ(w.FirstStale(1100), std::nullopt);
  EXPECT_EQ(w.FirstStale(1101), b);
  EXPECT_EQ(w.FirstStale(1250), a);  // both stale: the one added first (upstream)
  EXPECT_EQ(w.FirstStale(1250, a), b);
  ASSERT_TRUE(w.Feed(b, 1240, 1250).ok());
  EXPECT_EQ(w.FirstStale(1250), a);
  EXPECT_EQ(w.FirstStale(1250, a), std::nullopt);
  // Older data does not make an input older.
  ASSERT_TRUE(w.Feed(b, 900, 1250).ok());
  EXPECT_EQ(w.Age(b, 1250), 10);
}

TEST(Watchdogs, RejectsFutureStampsAndBadInputs) {
  Watchdogs w;
  const int a = *w.Add("joints", 30'000'000);
  EXPECT_FALSE(w.Feed(a, INT64_MAX, 0).ok());
  EXPECT_TRUE(w.Stale(a, 0));  // the poisoned stamp was not kept
  EXPECT_TRUE(w.Feed(a, Watchdogs::kMaxFutureNs, 0).ok());
  EXPECT_FALSE(w.Feed(7, 0, 0).ok());
  EXPECT_FALSE(w.Add("joints", 5).ok());
  EXPECT_FALSE(w.Add("x", 0).ok());
  EXPECT_FALSE(w.Add("", 5).ok());
  EXPECT_EQ(w.Find("joints"), a);
  EXPECT_EQ(w.Find("nope"), -1);
}

}  // namespace
}  // namespace ilot::risk
