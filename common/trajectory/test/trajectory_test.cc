#include "ilot/trajectory/trajectory.h"

#include <cmath>
#include <numbers>
#include <random>

#include "gtest/gtest.h"

namespace ilot::trajectory {
namespace {

Eigen::VectorXd V(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) out[i++] = x;
  return out;
}

// Clearance = distance to a point obstacle.
DistanceFn PointObstacle(Eigen::VectorXd o) {
  return [o](const Eigen::VectorXd& q) { return (q - o).norm(); };
}

TEST(FusionTest, WeightFollowsTheFormula) {
  EXPECT_DOUBLE_EQ(FusionWeight(0, 10, 0.5, 0.0), 1.0);  // touching: new path at once
  EXPECT_NEAR(FusionWeight(0, 10, 0.5, 100.0), 0.0, 1e-12);
  EXPECT_NEAR(FusionWeight(5, 10, 0.5, 100.0), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(FusionWeight(10, 10, 0.5, 100.0), 1.0);
  EXPECT_DOUBLE_EQ(FusionWeight(3, 10, 1.0, 0.2), std::min(1.0, 0.3 + 1.0 - std::tanh(0.2)));
}

TEST(FusionTest, FarFromObstaclesBlendsOverKNearThemSwitchesAtOnce) {
  Path cur, fresh;
  for (int k = 0; k < 15; ++k) {
    cur.push_back(V({0.0, static_cast<double>(k)}));
    fresh.push_back(V({1.0, static_cast<double>(k)}));
  }
  const auto far = FuseTrajectories(cur, fresh, [](const Eigen::VectorXd&) { return 1e3; },
                                    {.horizon = 10, .gamma = 0.5});
  ASSERT_TRUE(far.ok()) << far.status();
  ASSERT_EQ(far->size(), fresh.size());
  EXPECT_NEAR((*far)[0][0], 0.0, 1e-12);  // the robot's current point is kept
  for (int k = 0; k < 10; ++k) EXPECT_NEAR((*far)[k][0], k / 10.0, 1e-12) << k;
  for (int k = 10; k < 15; ++k) EXPECT_NEAR((*far)[k][0], 1.0, 1e-12) << k;
  const auto near = FuseTrajectories(cur, fresh, [](const Eigen::VectorXd&) { return 0.0; },
                                     {.horizon = 10, .gamma = 0.5});
  ASSERT_TRUE(near.ok());
  for (const auto& q : *near) EXPECT_NEAR(q[0], 1.0, 1e-12);
  // A shorter current trajectory: the new one past its end.
  const auto short_cur =
      FuseTrajectories({cur[0]}, fresh, [](const Eigen::VectorXd&) { return 1e3; }, {});
  ASSERT_TRUE(short_cur.ok());
  EXPECT_NEAR((*short_cur)[1][0], 1.0, 1e-12);
}

TEST(FusionTest, PeriodicJointsBlendTheShortWayRound) {
  const double pi = std::numbers::pi;
  const Path cur{V({pi - 0.1}), V({pi - 0.1})};
  const Path fresh{V({-pi + 0.1}), V({-pi + 0.1})};
  const auto dut = FuseTrajectories(cur, fresh, [](const Eigen::VectorXd&) { return 1e3; },
                                    {.horizon = 2, .gamma = 0.5, .period = {2 * pi}});
  ASSERT_TRUE(dut.ok());
  EXPECT_NEAR((*dut)[1][0], pi, 1e-9);  // halfway through +pi, not through 0
}

TEST(FusionTest, RejectsBadInput) {
  const DistanceFn d = [](const Eigen::VectorXd&) { return 1.0; };
  EXPECT_FALSE(FuseTrajectories({}, {}, d, {}).ok());
  EXPECT_FALSE(FuseTrajectories({V({0.0})}, {V({0.0})}, d, {.horizon = 0}).ok());
  EXPECT_FALSE(FuseTrajectories({V({0.0, 1.0})}, {V({0.0})}, d, {}).ok());
}

TEST(SpeedTest, ZeroBelowDSecuSqrtAboveCappedByCollaborativeLimit) {
  const SpeedParams p{.lambda = 2.0, .d_secu = 1.0, .collaborative_max = {10.0, 3.0}};
  EXPECT_EQ(MaxJointSpeed(0.99, 2, p), Eigen::VectorXd::Zero(2));
  const Eigen::VectorXd v = MaxJointSpeed(4.0, 2, p);
  EXPECT_DOUBLE_EQ(v[0], 4.0);
  EXPECT_DOUBLE_EQ(v[1], 3.0);
}

struct Check {
  double max_v_ratio = 0.0;
  double max_a_ratio = 0.0;
};

// Numerical differences of a timed trajectory against the documented limits.
Check CheckLimits(const TimedTrajectory& tr, const DistanceFn& dist, const JointLimits& lim,
                  const SpeedParams& sp) {
  Check c;
  const auto& w = tr.waypoints;
  const int n = static_cast<int>(w.front().q.size());
  std::vector<Eigen::VectorXd> vel;
  std::vector<double> dt;
  for (size_t j = 0; j + 1 < w.size(); ++j) {
    dt.push_back(w[j + 1].t - w[j].t);
    EXPECT_GT(dt.back(), 0.0) << "timestamps must increase";
    vel.push_back((w[j + 1].q - w[j].q) / dt.back());
    const Eigen::VectorXd cap = MaxJointSpeed(dist(w[j].q), n, sp)
                                    .cwiseMin(MaxJointSpeed(dist(w[j + 1].q), n, sp))
                                    .cwiseMin(lim.max_velocity);
    for (int i = 0; i < n; ++i)
      c.max_v_ratio = std::max(c.max_v_ratio, std::abs(vel.back()[i]) / cap[i]);
  }
  for (size_t j = 0; j <= vel.size(); ++j) {
    const Eigen::VectorXd prev = j == 0 ? Eigen::VectorXd::Zero(n) : vel[j - 1];
    const Eigen::VectorXd next = j == vel.size() ? Eigen::VectorXd::Zero(n) : vel[j];
    const double room = 0.5 * ((j == 0 ? 0.0 : dt[j - 1]) + (j == vel.size() ? 0.0 : dt[j]));
    const Eigen::VectorXd acc = (next - prev) / room;
    for (int i = 0; i < n; ++i) {
      c.max_a_ratio = std::max(c.max_a_ratio, std::abs(acc[i]) / lim.max_acceleration[i]);
    }
    const Eigen::VectorXd qdot = 0.5 * (prev + next);
    if (j == 0 || j == vel.size()) {
      EXPECT_TRUE(w[j].qdot.isZero());
    } else {
      EXPECT_TRUE(w[j].qdot.isApprox(qdot, 1e-9)) << j;
    }
  }
  return c;
}

TEST(ParametrizeTest, RespectsVelocityAndAccelerationLimitsAtEveryWaypoint) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> step(-0.15, 0.15);
  Path path{V({0.0, 0.0, 0.0})};
  for (int k = 0; k < 200; ++k) {
    path.push_back(path.back() + V({step(rng) + 0.05, step(rng), step(rng)}));
  }
  const DistanceFn dist = PointObstacle(V({5.0, 3.0, 0.0}));
  const JointLimits lim{.max_velocity = V({1.0, 0.8, 1.5}), .max_acceleration = V({2.0, 1.0, 3.0})};
  const SpeedParams sp{.lambda = 0.6, .d_secu = 0.2, .collaborative_max = {0.9, 0.9, 0.9}};
  const auto dut = Parametrize(path, dist, lim, sp);
  ASSERT_TRUE(dut.ok()) << dut.status();
  ASSERT_GE(dut->waypoints.size(), 2U);
  const Check c = CheckLimits(*dut, dist, lim, sp);
  EXPECT_LE(c.max_v_ratio, 1.0 + 1e-9);
  EXPECT_LE(c.max_a_ratio, 1.0 + 1e-9);
  EXPECT_GT(c.max_v_ratio, 0.3) << "the profile should use the limits, not crawl";
  EXPECT_DOUBLE_EQ(dut->waypoints.front().t, 0.0);
}

TEST(ParametrizeTest, StraightLineIsATrapezoid) {
  Path path;
  for (int k = 0; k <= 100; ++k) path.push_back(V({0.05 * k}));
  const JointLimits lim{.max_velocity = V({1.0}), .max_acceleration = V({2.0})};
  const SpeedParams sp{.lambda = 100.0};
  const auto dut = Parametrize(
      path, [](const Eigen::VectorXd&) { return 1e3; }, lim, sp);
  ASSERT_TRUE(dut.ok());
  const auto& w = dut->waypoints;
  EXPECT_NEAR(w[50].qdot[0], 1.0, 1e-6);  // cruising at the limit mid-way
  // 5 m at 1 m/s with 2 m/s^2 ramps: ideal 5.5 s; the discrete profile is a bit slower.
  EXPECT_GT(w.back().t, 5.4);
  EXPECT_LT(w.back().t, 6.5);
  const Check c = CheckLimits(
      *dut, [](const Eigen::VectorXd&) { return 1e3; }, lim, sp);
  EXPECT_LE(c.max_a_ratio, 1.0 + 1e-9);
}

TEST(ParametrizeTest, SpeedIsZeroBelowDSecu) {
  Path path;
  for (int k = 0; k <= 40; ++k) path.push_back(V({0.1 * k, 0.0}));
  const DistanceFn dist = PointObstacle(V({4.5, 0.0}));  // the path runs into it
  const JointLimits lim{.max_velocity = V({1.0, 1.0}), .max_acceleration = V({1.0, 1.0})};
  const SpeedParams sp{.lambda = 1.0, .d_secu = 1.0};
  const auto dut = Parametrize(path, dist, lim, sp);
  ASSERT_TRUE(dut.ok());
  EXPECT_TRUE(dut->stopped_early);
  for (const Waypoint& w : dut->waypoints) {
    EXPECT_GE(dist(w.q), 1.0 - 1e-12);  // never moves inside d_secu
  }
  EXPECT_TRUE(dut->waypoints.back().qdot.isZero());
  EXPECT_NEAR(dut->waypoints.back().q[0], 3.5, 1e-9);
  const Check c = CheckLimits(*dut, dist, lim, sp);
  EXPECT_LE(c.max_v_ratio, 1.0 + 1e-9);
  EXPECT_LE(c.max_a_ratio, 1.0 + 1e-9);
  // Starting inside d_secu: the robot does not start.
  const auto stuck = Parametrize(path, PointObstacle(V({0.2, 0.0})), lim, sp);
  ASSERT_TRUE(stuck.ok());
  ASSERT_EQ(stuck->waypoints.size(), 1U);
  EXPECT_TRUE(stuck->waypoints[0].qdot.isZero());
  EXPECT_TRUE(stuck->stopped_early);
}

TEST(ParametrizeTest, RejectsBadInput) {
  const DistanceFn d = [](const Eigen::VectorXd&) { return 1.0; };
  const JointLimits lim{.max_velocity = V({1.0}), .max_acceleration = V({1.0})};
  EXPECT_FALSE(Parametrize({}, d, lim, {}).ok());
  EXPECT_FALSE(Parametrize({V({0.0, 1.0})}, d, lim, {}).ok());
  EXPECT_FALSE(
      Parametrize({V({0.0})}, d, {.max_velocity = V({0.0}), .max_acceleration = V({1.0})}, {})
          .ok());
  EXPECT_FALSE(Parametrize({V({0.0})}, d, lim, {.lambda = 0.0}).ok());
}

Path Corner() {
  Path p;
  for (int k = 0; k <= 20; ++k) p.push_back(V({0.5 * k, 0.0}));
  for (int k = 1; k <= 20; ++k) p.push_back(V({10.0, 0.5 * k}));
  return p;
}

TEST(SmoothingTest, SmoothsFarFromObstaclesAndKeepsTheEnds) {
  const Path raw = Corner();
  const DistanceFn dist = PointObstacle(V({30.0, -30.0}));
  const SmoothedPath dut = SmoothBSpline(raw, 4, dist, 1.0);
  ASSERT_TRUE(dut.smoothed);
  EXPECT_TRUE(dut.path.front().isApprox(raw.front()));
  EXPECT_TRUE(dut.path.back().isApprox(raw.back()));
  // The corner is cut: no sample is at (10, 0).
  double nearest_corner = 1e9;
  for (const auto& q : dut.path)
    nearest_corner = std::min(nearest_corner, (q - V({10.0, 0.0})).norm());
  EXPECT_GT(nearest_corner, 0.05);
  // Smoothed paths time-parametrise like any other.
  const JointLimits lim{.max_velocity = V({1.0, 1.0}), .max_acceleration = V({1.0, 1.0})};
  EXPECT_TRUE(Parametrize(dut.path, dist, lim, {.lambda = 1.0}).ok());
}

TEST(SmoothingTest, FallsBackToTheRawPathWhenTheSplineCutsIntoDSecu) {
  const Path raw = Corner();
  // Inside the corner: the raw points keep >= 0.36, the spline (cutting ~0.083 per axis) 0.31.
  const DistanceFn dist = PointObstacle(V({9.7, 0.3}));
  for (const auto& q : raw) ASSERT_GE(dist(q), 0.33);
  const SmoothedPath dut = SmoothBSpline(raw, 4, dist, 0.33);
  EXPECT_FALSE(dut.smoothed);
  ASSERT_EQ(dut.path.size(), raw.size());
  for (size_t k = 0; k < raw.size(); ++k) EXPECT_TRUE(dut.path[k].isApprox(raw[k]));
}

// KeepPoints checks the part of its precondition that would read out of bounds.
TEST(ParametrizeSteps, KeepPointsAbortsOnAnEmptyPath) {
  const ilot::trajectory::DistanceFn far = [](const Eigen::VectorXd&) { return 10.0; };
  EXPECT_DEATH(ilot::trajectory::parametrize::KeepPoints({}, far, {}, {}, {}), "KeepPoints");
}

}  // namespace
}  // namespace ilot::trajectory

namespace ilot::trajectory {
namespace {

// Parametrize split into its steps: same outputs as the single function it was (figures
// recorded from the 169-line version on these seeded paths, to the last bit printed).
TEST(ParametrizeSteps, SameOutputsAsBeforeTheSplit) {
  struct Golden {
    int c;
    size_t waypoints, used;
    int stopped;
    double duration, sum_t, sum_qdot;
  };
  const Golden golden[] = {
      {0, 5, 5, 0, 0.64846273707450219, 1.7679294203185245, 1.5989658426147493},
      {1, 18, 18, 0, 2.6770426812802, 23.67064394708299, 15.129096866537967},
      {2, 31, 31, 0, 5.5604810733794627, 83.35045803514528, 23.667315611163399},
      {3, 44, 44, 0, 29.236327581277799, 684.39779581436312, 3.5247799831514586},
      {4, 27, 27, 1, 5.0875669783535509, 62.969845684644937, 18.498950748081047},
      {5, 70, 70, 0, 11.087950313754209, 396.57553714258609, -4.3053445577892919},
  };
  for (const Golden& g : golden) {
    const int c = g.c;
    std::mt19937_64 rng(77 + c);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int n = 2 + c % 3;
    const int pts = 5 + 13 * c;
    Path path;
    Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < pts; ++k) {
      for (int i = 0; i < n; ++i) q[i] += 0.2 * u(rng) + (c == 5 ? 0.0 : 0.05);
      path.push_back(q);
      if (k % 7 == 3) path.push_back(q);  // duplicates
    }
    const double lift = c == 4 ? 0.0 : 2.0;
    const DistanceFn dist = [lift](const Eigen::VectorXd& x) {
      return lift + 3.0 + 2.5 * std::sin(3 * x[0]);
    };
    const JointLimits lim{Eigen::VectorXd::Constant(n, 2.0),
                          Eigen::VectorXd::Constant(n, c == 3 ? 1.0 : 10.0)};
    const SpeedParams sp{0.5, 1.0, std::vector<double>(static_cast<size_t>(n), 1.5)};
    std::vector<double> period;
    if (c == 2) {
      period.assign(static_cast<size_t>(n), 0.0);
      period[1] = 2 * 3.14159265358979;
    }
    auto t = Parametrize(path, dist, lim, sp, period);
    ASSERT_TRUE(t.ok()) << t.status();
    double st = 0, sv = 0;
    for (const auto& w : t->waypoints) {
      st += w.t;
      sv += w.qdot.sum();
    }
    SCOPED_TRACE(c);
    EXPECT_EQ(t->waypoints.size(), g.waypoints);
    EXPECT_EQ(t->path_points_used, g.used);
    EXPECT_EQ(t->stopped_early ? 1 : 0, g.stopped);
    EXPECT_NEAR(t->waypoints.back().t, g.duration, 1e-13 * g.duration);
    EXPECT_NEAR(st, g.sum_t, 1e-13 * g.sum_t);
    EXPECT_NEAR(sv, g.sum_qdot, 1e-12 * std::abs(g.sum_qdot) + 1e-12);
  }
}

TEST(ParametrizeSteps, EachStepOnASmallPath) {
  const Path path = {Eigen::Vector2d(0, 0), Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0),
                     Eigen::Vector2d(2, 1), Eigen::Vector2d(3, 1)};
  const JointLimits lim{Eigen::Vector2d(2, 2), Eigen::Vector2d(4, 4)};
  const SpeedParams sp{1.0, 0.5, {}};
  EXPECT_TRUE(parametrize::CheckInputs(path, lim, sp, {}).ok());
  EXPECT_FALSE(parametrize::CheckInputs({}, lim, sp, {}).ok());
  EXPECT_FALSE(parametrize::CheckInputs(path, lim, {0.0, 0.5, {}}, {}).ok());
  // D = 4 everywhere but 0.1 at x >= 2.5: the duplicate goes, the path is cut before (3, 1).
  const DistanceFn dist = [](const Eigen::VectorXd& x) { return x[0] >= 2.5 ? 0.1 : 4.0; };
  const parametrize::KeptPoints kept = parametrize::KeepPoints(path, dist, lim, sp, {});
  ASSERT_EQ(kept.q.size(), 3U);
  EXPECT_TRUE(kept.stopped_early);
  EXPECT_DOUBLE_EQ(kept.cap[0][0], 2.0);  // min(lambda sqrt(4), max_velocity)
  std::vector<Eigen::VectorXd> delta = {kept.q[1] - kept.q[0], kept.q[2] - kept.q[1]};
  std::vector<double> r = parametrize::RateBounds(delta, kept.cap, lim.max_acceleration);
  ASSERT_EQ(r.size(), 2U);
  // End segments from rest: r <= sqrt(a / (2 dq)) = sqrt(2); the corner (0,1): r <= 2.
  EXPECT_DOUBLE_EQ(r[0], std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(r[1], std::sqrt(2.0));
  EXPECT_TRUE(parametrize::ShapeRates(delta, lim.max_acceleration, r));
  EXPECT_TRUE(parametrize::RatesRespectAcceleration(delta, lim.max_acceleration, 1, r[0], r[1]));
  EXPECT_FALSE(parametrize::RatesRespectAcceleration(delta, lim.max_acceleration, 1, 1.0, 100.0));
  const std::vector<double> dt = {1.0 / r[0], 1.0 / r[1]};
  const std::vector<Waypoint> w = parametrize::Assemble(kept.q, delta, dt);
  ASSERT_EQ(w.size(), 3U);
  EXPECT_DOUBLE_EQ(w[2].t, dt[0] + dt[1]);
  EXPECT_TRUE(w[0].qdot.isZero());
  EXPECT_TRUE(w[2].qdot.isZero());
  EXPECT_TRUE(w[1].qdot.isApprox(0.5 * (delta[0] / dt[0] + delta[1] / dt[1])));
  // The fallback meets every bound too (slower or equal).
  const std::vector<double> slow =
      parametrize::FallbackDurations(delta, kept.cap, lim.max_acceleration);
  EXPECT_TRUE(parametrize::RatesRespectAcceleration(delta, lim.max_acceleration, 1, 1 / slow[0],
                                                    1 / slow[1]));
  EXPECT_GE(slow[0] + slow[1], dt[0] + dt[1] - 1e-12);
}

}  // namespace
}  // namespace ilot::trajectory
