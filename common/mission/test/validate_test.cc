#include "ilot/mission/validate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ilot/robot/inverse_kinematics.h"

namespace ilot::mission {
namespace {

class ValidateTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto sc = scenario::Scenario::Load("scenarios/scara-table.yaml");
    ASSERT_TRUE(sc.ok()) << sc.status();
    scenario_ = new scenario::Scenario(*std::move(sc));
  }
  static void TearDownTestSuite() { delete scenario_; }
  static MissionRequest Station(const std::string& a, const std::string& b) {
    MissionRequest r;
    r.tasks.push_back({{a, {}, {}}, {b, {}, {}}});
    return r;
  }
  absl::StatusOr<ValidMission> Check(const MissionRequest& r) {
    return Validate(r, scenario_->stations, scenario_->robot, kNow);
  }
  // The request is refused with a message starting with `field`.
  void ExpectRefused(const MissionRequest& r, const std::string& field) {
    auto v = Check(r);
    ASSERT_FALSE(v.ok()) << field;
    EXPECT_EQ(v.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(v.status().message().substr(0, field.size() + 1), field + ":") << v.status();
  }
  static constexpr int64_t kNow = 1'800'000'000'000'000'000;
  static scenario::Scenario* scenario_;
};
scenario::Scenario* ValidateTest::scenario_ = nullptr;

TEST_F(ValidateTest, ResolvesStationsAndPoses) {
  MissionRequest r = Station("pick", "place");
  r.tasks.push_back({{"", {0.1, -0.2, -0.05, 0.0}, {}}, {"pick", {}, {}}});
  r.priority = 7;
  r.deadline_unix_ns = kNow + 1;
  r.idempotency_key = "order-1";
  auto v = Check(r);
  ASSERT_TRUE(v.ok()) << v.status();
  ASSERT_EQ(v->tasks.size(), 2u);
  EXPECT_EQ(v->tasks[0].pick_station, "pick");
  EXPECT_EQ(v->tasks[0].pick_q, scenario_->stations[0].q);
  EXPECT_EQ(v->tasks[0].place_q, scenario_->stations[1].q);
  EXPECT_EQ(v->tasks[1].pick_station, "");
  EXPECT_EQ(v->tasks[1].pick_q, (std::vector<double>{0.1, -0.2, -0.05, 0.0}));
  EXPECT_EQ(v->priority, 7);
  // The fingerprint tells requests apart, and only them.
  auto same = Check(r);
  EXPECT_EQ(same->fingerprint, v->fingerprint);
  r.priority = 8;
  EXPECT_NE(Check(r)->fingerprint, v->fingerprint);
}

TEST_F(ValidateTest, ResolvesAPositionByInverseKinematics) {
  const robot::RobotModel& robot = scenario_->robot;
  // The tool point of a known configuration, asked back as a position.
  const std::vector<double> q0 = {0.4, -0.9, -0.1};
  const Eigen::Vector3d p = robot::ToolPoint(robot, q0);
  MissionRequest r = Station("pick", "place");
  r.tasks[0].place = {"", {}, {p.x(), p.y(), p.z()}};
  auto v = Validate(r, scenario_->stations, robot, kNow, &robot);
  ASSERT_TRUE(v.ok()) << v.status();
  EXPECT_EQ(v->tasks[0].place_station, "");
  const std::vector<double> qp(v->tasks[0].place_q.begin(),
                               v->tasks[0].place_q.begin() + robot.planning_dofs());
  EXPECT_LT((robot::ToolPoint(robot, qp) - p).norm(), 1e-3);
  // Out of reach, not a 3-vector, not finite, or without the planning robot: refused.
  MissionRequest far = Station("pick", "place");
  far.tasks[0].pick = {"", {}, {5.0, 0.0, 0.0}};
  auto bad = Validate(far, scenario_->stations, robot, kNow, &robot);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().rfind("tasks[0].pick.position_m: unreachable", 0), 0u)
      << bad.status();
  far.tasks[0].pick = {"", {}, {0.1, 0.2}};
  EXPECT_EQ(Validate(far, scenario_->stations, robot, kNow, &robot)
                .status()
                .message()
                .rfind("tasks[0].pick.position_m:", 0),
            0u);
  far.tasks[0].pick = {"", {}, {0.1, std::nan(""), 0.0}};
  EXPECT_FALSE(Validate(far, scenario_->stations, robot, kNow, &robot).ok());
  EXPECT_FALSE(Validate(r, scenario_->stations, robot, kNow).ok());
}

TEST_F(ValidateTest, RefusesBadRequestsNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  ExpectRefused(MissionRequest{}, "tasks");
  MissionRequest big;
  for (std::size_t i = 0; i <= kMaxTasks; ++i)
    big.tasks.push_back({{"pick", {}, {}}, {"place", {}, {}}});
  ExpectRefused(big, "tasks");
  big.tasks.pop_back();
  EXPECT_TRUE(Check(big).ok()) << "exactly kMaxTasks is fine";

  MissionRequest r = Station("pick", "place");
  r.tasks.push_back({{"pick", {}, {}}, {"oven", {}, {}}});
  ExpectRefused(r, "tasks[1].place.station");
  EXPECT_NE(Check(r).status().message().find("stations: pick, place"), std::string::npos);

  ExpectRefused(Station("", "place"), "tasks[0].pick");
  MissionRequest both = Station("pick", "place");
  both.tasks[0].place.joints = {0, 0, 0, 0};
  ExpectRefused(both, "tasks[0].place");

  for (const auto& [q, field] : std::vector<std::pair<std::vector<double>, std::string>>{
           {{0, 0, 0}, "tasks[0].pick.joints"},
           {{nan, 0, 0, 0}, "tasks[0].pick.joints[0] (q1)"},
           {{0, inf, 0, 0}, "tasks[0].pick.joints[1] (q2)"},
           {{0, 0, 0.05, 0}, "tasks[0].pick.joints[2] (q3)"},    // prismatic, max 0
           {{2.5, 0, 0, 0}, "tasks[0].pick.joints[0] (q1)"}}) {  // 143 deg > 140
    MissionRequest j;
    j.tasks.push_back({{"", q, {}}, {"place", {}, {}}});
    ExpectRefused(j, field);
  }

  MissionRequest p = Station("pick", "place");
  p.priority = 101;
  ExpectRefused(p, "priority");
  p.priority = -1;
  ExpectRefused(p, "priority");

  MissionRequest d = Station("pick", "place");
  d.deadline_unix_ns = kNow;
  ExpectRefused(d, "deadline_unix_ns");
  d.deadline_unix_ns = -5;
  ExpectRefused(d, "deadline_unix_ns");

  MissionRequest k = Station("pick", "place");
  k.idempotency_key = std::string(kMaxIdempotencyKey + 1, 'a');
  ExpectRefused(k, "idempotency_key");
  k.idempotency_key = "bad\nkey";
  ExpectRefused(k, "idempotency_key");
  MissionRequest desc = Station("pick", "place");
  desc.description = std::string(kMaxDescription + 1, 'x');
  ExpectRefused(desc, "description");

  EXPECT_TRUE(ValidateReason("operator: gripper check", "reason").ok());
  EXPECT_FALSE(ValidateReason(std::string(kMaxReason + 1, 'r'), "reason").ok());
  EXPECT_FALSE(ValidateReason("a\x01", "reason").ok());
}

}  // namespace
}  // namespace ilot::mission
