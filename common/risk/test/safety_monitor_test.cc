#include "ilot/risk/safety_monitor.h"

#include <gtest/gtest.h>

#include <cmath>

#include "ilot/risk/monitor_config.h"

namespace ilot::risk {
namespace {

constexpr int64_t kMs = 1'000'000;

class SafetyMonitorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto r = robot::RobotModel::Load("robots/baxter-right.yaml");
    ASSERT_TRUE(r.ok()) << r.status();
    robot_ = std::make_unique<robot::RobotModel>(*std::move(r));
    grid_ = *robot_->reference_grid();
    config_.floor_z_m = -0.9;
    config_.person_height_m = 2.5;  // taller than the raised arm (q_ reaches up to 1.2 m)
    config_.zones = {
        {"cell_core", ZoneKind::kRobotOnly, {{-0.3, -0.3}, {0.3, -0.3}, {0.3, 0.3}, {-0.3, 0.3}}}};
    q_.assign(robot_->joints().size(), 0.0);
    q_[3] = 0.3;  // the arm reaches forward at about the base's height
  }
  void Make() {
    auto m = SafetyMonitor::Create(*robot_, grid_, config_, inputs_, clock_);
    ASSERT_TRUE(m.ok()) << m.status();
    m_ = *std::move(m);
  }
  int64_t Now() const { return clock_.UnixNs(); }
  // Fresh data on every input, the robot at q_ moving S0 and S1 (0.6, 0.5 rad/s) along its plan.
  void FeedAll(bool plan = true) {  // NOLINT(readability-function-size)
    for (const InputSpec& in : inputs_) {
      if (in.name == "joints" || in.name == "grid" || in.name == "people" ||
          in.name == "trajectory") {
        continue;
      }
      ASSERT_TRUE(m_->OnInput(m_->input(in.name), Now()).ok());
    }
    ASSERT_TRUE(m_->OnJoints(Now(), q_, {}).ok());
    ASSERT_TRUE(m_->OnGrid(Now(), {}, {}, false).ok());
    ASSERT_TRUE(m_->OnPeople(Now(), people_).ok());
    if (plan) {
      PlannedMotion p;
      for (int i = 0; i <= 20; ++i) {
        std::vector<double> q = q_;
        q[0] += 0.6 * 0.1 * i;
        q[1] += 0.5 * 0.1 * i;
        p.q.push_back(q);
        std::vector<double> qd(q.size(), 0.0);
        qd[0] = 0.6;
        qd[1] = 0.5;
        p.qdot.push_back(qd);
        p.t_s.push_back(0.1 * i);
      }
      ASSERT_TRUE(m_->OnPlan(Now(), std::move(p)).ok());
    }
  }
  // Fresh data now on every input but `skip` (no people, an empty plan and grid delta).
  void FeedAllBut(const std::string& skip) {
    for (const InputSpec& in : inputs_) {
      if (in.name == skip) continue;
      if (in.name == "joints") {
        ASSERT_TRUE(m_->OnJoints(Now(), q_, {}).ok());
      } else if (in.name == "grid") {
        ASSERT_TRUE(m_->OnGrid(Now(), {}, {}, false).ok());
      } else if (in.name == "people") {
        ASSERT_TRUE(m_->OnPeople(Now(), {}).ok());
      } else if (in.name == "trajectory") {
        ASSERT_TRUE(m_->OnPlan(Now(), {}).ok());
      } else {
        ASSERT_TRUE(m_->OnInput(m_->input(in.name), Now()).ok());
      }
    }
  }
  // A person as a column of human cells: radius 0.15 m about (x, y), floor to 1.8 m.
  void PersonCells(const Eigen::Vector2d& xy) {
    std::vector<uint32_t> cells;
    for (int64_t c = 0; c < grid_.Cells(); ++c) {
      const Eigen::Vector3d x = grid_.Center(c);
      if ((x.head<2>() - xy).norm() <= 0.15 && x.z() - config_.floor_z_m <= 1.8) {
        cells.push_back(static_cast<uint32_t>(c));
      }
    }
    const std::vector<uint8_t> labels(cells.size(), 4);
    ASSERT_TRUE(m_->OnGrid(Now(), cells, labels, true).ok());
  }
  Eigen::Vector3d Effector() const {  // (0.33, 0, 1.21) m in frame 0
    return ControlPointStates(*robot_, q_).back().p_0;
  }

  std::unique_ptr<robot::RobotModel> robot_;
  grid::WorkspaceGrid grid_;
  MonitorConfig config_;
  std::vector<InputSpec> inputs_{{"joints", 30 * kMs},  {"grid", 300 * kMs},
                                 {"people", 300 * kMs}, {"trajectory", 300 * kMs},
                                 {"cspace", 300 * kMs}, {"sensor:tof_left", 200 * kMs}};
  util::SimulatedClock clock_;
  std::vector<double> q_;
  std::vector<TrackedHuman> people_;
  std::unique_ptr<SafetyMonitor> m_;
};

TEST_F(SafetyMonitorTest, FullSpeedWithNobodyAround) {
  Make();
  FeedAll();
  const Decision d = m_->Tick();
  EXPECT_FALSE(d.stop) << d.reason;
  EXPECT_EQ(d.speed_override, 1.0);
  EXPECT_EQ(d.reason, "");
  ASSERT_EQ(d.points.size(), 3U);
  EXPECT_TRUE(std::isinf(d.points[0].separation_m));
  EXPECT_GT(d.points[2].planned_speed_mps, 0.1);
  EXPECT_EQ(d.points[2].ksp.k, 0.0);
}

TEST_F(SafetyMonitorTest, OverrideFallsMonotonicallyThenStopsThenResumes) {
  Make();
  FeedAll();
  const Eigen::Vector3d e = Effector();
  const Eigen::Vector2d away = Eigen::Vector2d(e.x(), e.y()).normalized();
  double previous = 1.0;
  bool slowed = false;
  // The grid spans about 1 m around the base: far away the person is a track only, close by
  // also human cells.
  for (double dist = 3.0; dist > 0.4; dist -= 0.01) {
    clock_.AdvanceNs(10 * kMs);
    people_ = {{1, e.head<2>() + away * dist, {0, 0}}};
    FeedAll();
    PersonCells(e.head<2>() + away * dist);
    const Decision d = m_->Tick();
    EXPECT_LE(d.speed_override, previous + 1e-12) << dist;
    previous = d.speed_override;
    slowed |= d.speed_override > 0 && d.speed_override < 1;
    if (dist < 0.6) {
      EXPECT_TRUE(d.stop) << dist;
      EXPECT_EQ(d.reason.rfind("separation:", 0), 0U) << d.reason;
    }
  }
  EXPECT_TRUE(slowed);
  // Risk grows as they come close.
  EXPECT_GT(m_->last().points.back().ksp.k, 0.5);
  // They leave: the separation stop holds for release_hold_s, then releases by itself.
  clock_.AdvanceNs(10 * kMs);
  people_.clear();
  FeedAll();
  PersonCells(e.head<2>() + away * 3.0);
  EXPECT_TRUE(m_->Tick().stop);
  clock_.AdvanceNs(190 * kMs);
  FeedAll();
  EXPECT_TRUE(m_->Tick().stop);
  clock_.AdvanceNs(10 * kMs);
  FeedAll();
  const Decision d = m_->Tick();
  EXPECT_FALSE(d.stop) << d.reason;
  EXPECT_EQ(d.speed_override, 1.0);
}

TEST_F(SafetyMonitorTest, DirectionalSpeedsLetTheRobotMoveAwayFaster) {
  Make();
  FeedAll();
  const Eigen::Vector3d e = Effector();
  // A person 1.0 m away along y: the plan moves S0, mostly across y.
  PersonCells(e.head<2>() + Eigen::Vector2d(0.0, 1.0));
  const double full = m_->Tick().speed_override;
  config_.ssm.directional = true;
  Make();
  FeedAll();
  PersonCells(e.head<2>() + Eigen::Vector2d(0.0, 1.0));
  const double directional = m_->Tick().speed_override;
  EXPECT_GE(directional, full);
}

TEST_F(SafetyMonitorTest, TrackedPersonUsesTheMeasuredSpeedWhenFaster) {
  Make();
  FeedAll();
  const Eigen::Vector3d e = Effector();
  people_ = {{1, e.head<2>() + Eigen::Vector2d(1.4, 0), Eigen::Vector2d(0, 0)}};
  FeedAll();
  const Decision slow = m_->Tick();
  EXPECT_NEAR(slow.points.back().human_speed_mps, 1.6, 1e-12);  // the default floor
  EXPECT_NEAR(slow.points.back().separation_m, 1.4 - 0.25 - 0.08, 1e-9);
  people_[0].velocity_0 = {-2.5, 0};
  FeedAll();
  const Decision fast = m_->Tick();
  EXPECT_NEAR(fast.points.back().human_speed_mps, 2.5, 1e-12);
  EXPECT_LE(fast.speed_override, slow.speed_override);
}

TEST_F(SafetyMonitorTest, RobotOnlyZoneLatchesAndNeedsAResetWhenConfigured) {
  config_.reset_required = true;
  Make();
  FeedAll();
  people_ = {{1, {0.1, 0.0}, {0, 0}}};
  FeedAll();
  Decision d = m_->Tick();
  EXPECT_TRUE(d.stop);
  EXPECT_EQ(d.reason, "zone:cell_core");
  EXPECT_FALSE(m_->Reset().ok());  // still inside
  people_ = {{1, {2.5, 2.5}, {0, 0}}};
  clock_.AdvanceNs(300 * kMs);
  FeedAll();
  d = m_->Tick();
  EXPECT_TRUE(d.stop);  // cause gone, held for the reset
  clock_.AdvanceNs(300 * kMs);
  FeedAll();
  d = m_->Tick();
  EXPECT_TRUE(d.stop);
  EXPECT_TRUE(d.awaiting_reset);
  ASSERT_TRUE(m_->Reset().ok());
  FeedAll();
  d = m_->Tick();
  EXPECT_FALSE(d.stop) << d.reason;
}

TEST_F(SafetyMonitorTest, LegCellsInTheZoneStopBeforeATrackExists) {
  config_.floor_z_m = grid_.origin_0.z();  // the grid's bottom cells are leg height
  Make();
  FeedAll();
  PersonCells({0.2, 0.0});
  const Decision d = m_->Tick();
  EXPECT_TRUE(d.stop);
  EXPECT_EQ(d.reason, "zone:cell_core");
}

TEST_F(SafetyMonitorTest, EveryInputHasAWatchdog) {
  for (const InputSpec& in : inputs_) {
    Make();
    FeedAll();
    ASSERT_FALSE(m_->Tick().stop) << in.name;
    // Everything but `in` stays fresh.
    const int64_t start = Now();
    for (int64_t t = 0; t <= in.deadline_ns; t += kMs) {
      clock_.SetMonotonicNs(clock_.MonotonicNs() + kMs);
      FeedAllBut(in.name);
      const Decision d = m_->Tick();
      if (Now() - start <= in.deadline_ns) {
        EXPECT_FALSE(d.stop) << in.name << " at " << (Now() - start) << ": " << d.reason;
      } else {
        EXPECT_TRUE(d.stop) << in.name;
        EXPECT_EQ(d.reason, "stale:" + in.name);
        // The age the decision used is recorded.
        EXPECT_GT(d.ages[static_cast<std::size_t>(m_->input(in.name))].age_ns, in.deadline_ns);
      }
    }
    // Recovery needs fresh data on every input, for release_hold_s.
    FeedAll();
    EXPECT_TRUE(m_->Tick().stop);
    clock_.AdvanceNs(200 * kMs);
    FeedAll();
    EXPECT_FALSE(m_->Tick().stop) << in.name;
  }
}

// A still cell: perception sends no grid delta, only its people update after every fused frame,
// which says the grid is current; without it the grid turns stale.
TEST_F(SafetyMonitorTest, AStillGridStaysFreshWhileItsSourceSaysItIsCurrent) {
  Make();
  FeedAll();
  const int64_t grid_deadline = 300 * kMs;
  for (int64_t t = 0; t < 4 * grid_deadline; t += 10 * kMs) {  // no delta at all
    clock_.AdvanceNs(10 * kMs);
    FeedAllBut("grid");
    ASSERT_TRUE(m_->OnGridCurrent(Now()).ok());
    const Decision d = m_->Tick();
    ASSERT_FALSE(d.stop) << d.reason;
  }
  bool stopped = false;
  for (int64_t t = 0; t <= grid_deadline + 20 * kMs; t += 10 * kMs) {  // its source is silent
    clock_.AdvanceNs(10 * kMs);
    FeedAllBut("grid");
    const Decision d = m_->Tick();
    if (d.stop) {
      EXPECT_EQ(d.reason, "stale:grid");
      stopped = true;
      break;
    }
  }
  EXPECT_TRUE(stopped);
}

TEST_F(SafetyMonitorTest, StaleAtStartUp) {
  Make();
  const Decision d = m_->Tick();
  EXPECT_TRUE(d.stop);
  EXPECT_EQ(d.reason.rfind("stale:", 0), 0U);
}

TEST_F(SafetyMonitorTest, DecisionLogIsBoundedAndRecordsChanges) {
  config_.log_capacity = 3;
  config_.release_hold_s = 0;
  Make();
  FeedAll();
  for (int i = 0; i < 6; ++i) {
    people_ = i % 2 == 0 ? std::vector<TrackedHuman>{{1, {0.0, 0.0}, {0, 0}}}
                         : std::vector<TrackedHuman>{};
    FeedAll();
    m_->Tick();
    FeedAll();
    m_->Tick();  // unchanged: not logged
  }
  ASSERT_EQ(m_->log().size(), 3U);
  EXPECT_LT(m_->log()[0].sequence, m_->log()[1].sequence);
  EXPECT_EQ(m_->log().back().sequence, 11U);
  for (const Decision& d : m_->log()) EXPECT_TRUE(d.changed);
}

TEST_F(SafetyMonitorTest, RejectsBadInputsWithoutApplyingThem) {
  Make();
  FeedAll();
  EXPECT_FALSE(m_->OnJoints(Now(), std::vector<double>(3, 0.0), {}).ok());
  std::vector<double> nan = q_;
  nan[2] = std::nan("");
  EXPECT_NE(m_->OnJoints(Now(), nan, {}).message().find("positions[2]"), std::string::npos);
  const uint32_t cells[] = {5};
  const uint8_t labels[] = {4};
  EXPECT_FALSE(m_->OnGrid(INT64_MAX, cells, labels, false).ok());
  EXPECT_EQ(m_->field().human_cells(), 0);
  EXPECT_FALSE(m_->OnPeople(Now(), {{1, {std::nan(""), 0}, {0, 0}}}).ok());
  PlannedMotion bad;
  bad.q = {q_};
  bad.t_s = {0, 1};
  EXPECT_FALSE(m_->OnPlan(Now(), bad).ok());
}

TEST_F(SafetyMonitorTest, CreateChecksItsInputs) {
  config_.person_radius_m = -1;
  EXPECT_FALSE(SafetyMonitor::Create(*robot_, grid_, config_, inputs_, clock_).ok());
  config_ = {};
  inputs_.push_back({"grid", 5});
  EXPECT_FALSE(SafetyMonitor::Create(*robot_, grid_, config_, inputs_, clock_).ok());
  auto bare = robot::RobotModel::Parse(
      "name: x\njoints:\n  - {name: a, type: revolute, min_deg: -90, max_deg: 90}\n"
      "cspace: {joints: [a], step: [10]}\nbodies:\n  - {name: b, frame: 1, shapes: [{type: "
      "sphere, center: [0, 0, 0], radius: 0.1}]}\n",
      "x.yaml");
  ASSERT_TRUE(bare.ok()) << bare.status();
  EXPECT_NE(
      SafetyMonitor::Create(*bare, grid_, {}, {}, clock_).status().message().find("control_points"),
      std::string::npos);
}

TEST(InPolygon, EvenOddWithBoundary) {
  const std::vector<Eigen::Vector2d> sq{{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  EXPECT_TRUE(InPolygon(sq, {0.5, 0.5}));
  EXPECT_TRUE(InPolygon(sq, {1.0, 0.5}));
  EXPECT_FALSE(InPolygon(sq, {1.5, 0.5}));
  const std::vector<Eigen::Vector2d> l{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  EXPECT_FALSE(InPolygon(l, {1.5, 1.5}));
  EXPECT_TRUE(InPolygon(l, {0.5, 1.5}));
}

}  // namespace
}  // namespace ilot::risk

namespace ilot::risk {
namespace {

TEST_F(SafetyMonitorTest, NoTrajectoriesNeededOnceThePlanIsDone) {
  Make();
  FeedAll();
  PlannedMotion done;  // one waypoint: where the robot is
  done.q = {q_};
  done.t_s = {0};
  ASSERT_TRUE(m_->OnPlan(Now(), done).ok());
  const int plan = m_->input("trajectory");
  for (int i = 0; i < 50; ++i) {
    clock_.AdvanceNs(10 * kMs);
    for (int k = 0; k < m_->watchdogs().size(); ++k) {
      if (k != plan && k != m_->input("joints")) {
        ASSERT_TRUE(m_->OnInput(k, Now()).ok());
      }
    }
    ASSERT_TRUE(m_->OnJoints(Now(), q_, {}).ok());
    const Decision d = m_->Tick();
    EXPECT_FALSE(d.stop) << d.reason;
  }
  EXPECT_TRUE(m_->watchdogs().Stale(plan, Now()));
}

TEST(MonitorSection, ReadsEveryConstantAndNamesBadOnes) {
  auto read = [](const std::string& text) {
    return util::ReadYaml<MonitorSection>(
        text, "cell.yaml",
        [](const util::YamlReader& rd, const YAML::Node& root) -> absl::StatusOr<MonitorSection> {
          return ReadMonitorSection(rd, root["safety"], "safety");
        });
  };
  auto ok = read(
      "safety:\n  ssm: {reaction_time_s: 0.05, human_speed_mps: 2.0, directional: true}\n"
      "  fischer: {e: 3}\n  reset_required: true\n  deadline_periods: 4\n");
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->config.ssm.reaction_time_s, 0.05);
  EXPECT_EQ(ok->config.ssm.default_human_speed_mps, 2.0);
  EXPECT_TRUE(ok->config.ssm.directional);
  EXPECT_EQ(ok->config.fischer.e, 3.0);
  EXPECT_TRUE(ok->config.reset_required);
  EXPECT_EQ(ok->rates.deadline_periods, 4.0);
  EXPECT_EQ(ok->rates.control_rate_hz, 100.0);
  auto typo = read("safety:\n  ssm: {reaction_tme_s: 0.05}\n");
  EXPECT_NE(typo.status().message().find("cell.yaml:2:9: safety.ssm.reaction_tme_s"),
            std::string::npos)
      << typo.status();
  auto neg = read("safety:\n  ssm: {intrusion_m: -1}\n");
  EXPECT_NE(neg.status().message().find("safety.ssm.intrusion_m"), std::string::npos);
  auto nan = read("safety:\n  person_radius_m: .nan\n");
  EXPECT_FALSE(nan.ok());
  EXPECT_FALSE(read("safety:\n  control_rate_hz: 5\n").ok());
  EXPECT_TRUE(read("name: x\n").ok());
}

}  // namespace
}  // namespace ilot::risk

namespace ilot::risk {
namespace {

// A robot moving on a trajectory the monitor was not shown is limited by its measured speed.
TEST_F(SafetyMonitorTest, MotionWithoutAPlanIsLimitedByItsMeasuredSpeed) {
  Make();
  FeedAll(false);
  std::vector<double> qdot(q_.size(), 0.0);
  qdot[1] = 1.0;
  ASSERT_TRUE(m_->OnJoints(Now(), q_, qdot).ok());
  const Eigen::Vector3d e = Effector();
  people_ = {{1, e.head<2>() + Eigen::Vector2d(1.0, 0), {0, 0}}};
  ASSERT_TRUE(m_->OnPeople(Now(), people_).ok());
  const Decision d = m_->Tick();
  EXPECT_GT(d.points.back().planned_speed_mps, 0.5);
  EXPECT_LT(d.speed_override, 1.0);
  EXPECT_FALSE(d.stop) << d.reason;
}

}  // namespace
}  // namespace ilot::risk
