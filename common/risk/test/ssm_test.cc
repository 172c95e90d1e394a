#include "ilot/risk/ssm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ilot::risk {
namespace {

// ../shared/notes/ssm.md: a_s = 2.5 m/s^2, T_r = 0.1 s, T_s = 0.3 s, v_h = 1.6 m/s, C = 0.10 m,
// Z_d = 0.05 m, Z_r = 0.02 m.
SsmParams Worked() {
  SsmParams p;
  p.reaction_time_s = 0.1;
  p.stopping_time_s = 0.3;
  p.intrusion_m = 0.10;
  p.human_uncertainty_m = 0.05;
  p.robot_uncertainty_m = 0.02;
  return p;
}
const Stopping kStop{.deceleration_mps2 = 2.5, .table = {}};

TEST(Ssm, WorkedExamples) {
  // S = 1.50: D' = 1.50 - 1.6 * 0.4 - 0.17 = 0.69 -> v_r = 2.5 (-0.1 + sqrt(0.01 + 0.552)).
  EXPECT_NEAR(SeparationMargin(Worked(), kStop, 1.50, 1.6), 0.69, 1e-12);
  EXPECT_NEAR(AllowedSpeed(Worked(), kStop, 1.50, 1.6), 2.5 * (-0.1 + std::sqrt(0.562)), 1e-12);
  EXPECT_NEAR(AllowedSpeed(Worked(), kStop, 1.50, 1.6), 1.624, 1e-3);
  // Check: v T_r + v^2 / 2a = D'.
  const double v = AllowedSpeed(Worked(), kStop, 1.50, 1.6);
  EXPECT_NEAR(v * 0.1 + v * v / 5.0, 0.69, 1e-12);
  // S = 0.90: D' = 0.09 -> v_r = 2.5 (-0.1 + sqrt(0.082)) = 0.4659.
  EXPECT_NEAR(AllowedSpeed(Worked(), kStop, 0.90, 1.6), 0.466, 1e-3);
  // S = 0.80: D' = -0.01 -> stop.
  EXPECT_LT(SeparationMargin(Worked(), kStop, 0.80, 1.6), 0);
  EXPECT_EQ(AllowedSpeed(Worked(), kStop, 0.80, 1.6), 0.0);
  // S_p at the allowed speed is the separation.
  EXPECT_NEAR(ProtectiveSeparation(Worked(), kStop, 1.6, v), 1.50, 1e-12);
}

TEST(Ssm, BisectionMatchesTheClosedForm) {
  // A table that never exceeds the constant deceleration's distances and times leaves S_p as
  // it is, but switches AllowedSpeed to its bisection.
  Stopping with_table = kStop;
  with_table.table = {{0.5, 0.01, 0.05}, {1.0, 0.05, 0.1}};
  for (double s : {0.85, 0.9, 1.2, 1.5, 3.0}) {
    EXPECT_NEAR(AllowedSpeed(Worked(), with_table, s, 1.6), AllowedSpeed(Worked(), kStop, s, 1.6),
                1e-9)
        << s;
  }
}

TEST(Ssm, StoppingTimeFromTheRobotWhenNotFixed) {
  SsmParams p = Worked();
  p.stopping_time_s = 0;  // T_s = v / a
  // v_r = 1: S_p = 1.6 (0.1 + 0.4) + 0.1 + 0.2 + 0.17 = 1.27.
  EXPECT_NEAR(ProtectiveSeparation(p, kStop, 1.6, 1.0), 1.27, 1e-12);
  EXPECT_NEAR(AllowedSpeed(p, kStop, 1.27, 1.6), 1.0, 1e-9);
}

TEST(Ssm, TableLongerThanTheDecelerationWins) {
  Stopping s = kStop;
  s.table = {{0.5, 0.2, 0.5}, {1.0, 0.6, 0.9}};
  EXPECT_NEAR(s.Distance(1.0), 0.6, 1e-12);                     // > 1 / 5
  EXPECT_NEAR(s.Distance(0.75), 0.4, 1e-12);                    // interpolated
  EXPECT_NEAR(s.Distance(2.0), std::max(0.6 * 4, 0.8), 1e-12);  // quadratic past the table
  EXPECT_NEAR(s.Time(0.25), std::max(0.25, 0.1), 1e-12);
  EXPECT_NEAR(s.Distance(0.1), std::max(0.04, 0.002), 1e-12);
}

TEST(Ssm, AllowedSpeedIsMonotoneInSeparationAndSpeed) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> sep(0.0, 4.0), vh(0.0, 2.5);
  SsmParams p = Worked();
  p.stopping_time_s = 0;
  for (int i = 0; i < 2000; ++i) {
    const double s1 = sep(rng), s2 = s1 + sep(rng) * 0.1, v = vh(rng);
    EXPECT_LE(AllowedSpeed(p, kStop, s1, v), AllowedSpeed(p, kStop, s2, v) + 1e-12);
    EXPECT_GE(AllowedSpeed(p, kStop, s1, v), AllowedSpeed(p, kStop, s1, v + 0.1) - 1e-12);
    EXPECT_GE(SpeedRatio(AllowedSpeed(p, kStop, s1, v), 1.0), 0.0);
    EXPECT_LE(SpeedRatio(AllowedSpeed(p, kStop, s1, v), 1.0),
              SpeedRatio(AllowedSpeed(p, kStop, s2, v), 1.0) + 1e-12);
  }
}

TEST(Ssm, SpeedRatio) {
  EXPECT_EQ(SpeedRatio(0.5, 1.0), 0.5);
  EXPECT_EQ(SpeedRatio(2.0, 1.0), 1.0);
  EXPECT_EQ(SpeedRatio(0.0, 0.0), 1.0);  // not moving: nothing to slow
  EXPECT_EQ(SpeedRatio(0.0, 0.3), 0.0);
}

TEST(Ssm, ValidateNamesTheField) {
  SsmParams p;
  p.intrusion_m = std::nan("");
  EXPECT_NE(p.Validate().message().find("intrusion_m"), std::string::npos);
  p = {};
  p.reaction_time_s = -1;
  EXPECT_NE(p.Validate().message().find("reaction_time_s"), std::string::npos);
}

}  // namespace
}  // namespace ilot::risk
