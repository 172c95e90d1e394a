#include "ilot/risk/fischer.h"

#include <gtest/gtest.h>

namespace ilot::risk {
namespace {

TEST(Fischer, HazardKFollowsTheDigest) {
  const FischerParams f;
  // Shoulder, D_corpsR = 0.15: rho_tot = 0.15 + 0.15 + 0.85 + 0 = 1.15.
  EXPECT_EQ(HazardK(f, 1.15, 0.15), 0.0);
  EXPECT_EQ(HazardK(f, 2.0, 0.15), 0.0);
  EXPECT_EQ(HazardK(f, 0.15, 0.15), 1.0);
  EXPECT_EQ(HazardK(f, 0.05, 0.15), 1.0);
  EXPECT_NEAR(HazardK(f, 0.65, 0.15), (1.15 - 0.65) / (1.15 - 0.15), 1e-12);  // 0.5
  // Wrist, 0.08: rho_tot = 1.08; at 0.58: (1.08 - 0.58) / 1.0 = 0.5.
  EXPECT_NEAR(HazardK(f, 0.58, 0.08), 0.5, 1e-12);
}

TEST(Fischer, SeverityAndProbability) {
  const FischerParams f;
  // Converging at 1 m/s (robot) and 0.5 m/s (human) along u, 1.0 m high (Lf 2), robot 12 kg:
  // S = 3 * 2 * 2 * (1 + (12 * 1 + 40 * 0.5) * 1.5) = 12 * 49; P = 2 * 5 * (1 + 1).
  const Ksp r = Evaluate(f, 0.65, 0.15, 1.0, 12.0, {1, 0, 0}, {-0.5, 0, 0}, {1, 0, 0});
  EXPECT_NEAR(r.k, 0.5, 1e-12);
  EXPECT_NEAR(r.s, 588.0, 1e-9);
  EXPECT_NEAR(r.p, 20.0, 1e-12);
  // Separating: no convergence term, S = Col De Lf; head height (Lf 4).
  const Ksp away = Evaluate(f, 0.65, 0.15, 1.8, 12.0, {-1, 0, 0}, {0, 0, 0}, {1, 0, 0});
  EXPECT_NEAR(away.s, 3 * 2 * 4.0, 1e-12);
  // No person: K = 0.
  EXPECT_EQ(Evaluate(f, 1e9, 0.15, 1.0, 12.0, {1, 0, 0}, {}, {0, 0, 0}).k, 0.0);
}

TEST(Fischer, LimbBands) {
  const FischerParams f;
  EXPECT_EQ(LimbFactor(f, 0.3), 1.0);
  EXPECT_EQ(LimbFactor(f, 1.0), 2.0);
  EXPECT_EQ(LimbFactor(f, 1.5), 3.0);
  EXPECT_EQ(LimbFactor(f, 1.7), 4.0);
  EXPECT_EQ(LimbFactor(f, 3.0), 4.0);
  FischerParams bad;
  bad.limb_bands = {{1.0, 1.0}, {0.5, 2.0}};
  EXPECT_FALSE(bad.Validate().ok());
}

}  // namespace
}  // namespace ilot::risk
