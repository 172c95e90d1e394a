// The planning service's checks of the cspace service it connects to (robot, C-space dims, LUT
// content hash: another is not used and planning is NOT_SERVING), against fake cspace services.
// The planning service's locking: it keeps answering while a replan runs (the replan holds no
// service lock), and a newer C-space update stops the running, now stale, replan, which is then
// not published. In-process, without a cspace service: C-space states are offered directly.
#include "planning_service.h"

#include <atomic>
#include <chrono>
#include <future>
#include <limits>
#include <tuple>
#include <vector>

#include "gtest/gtest.h"

namespace ilot::planningsvc {
namespace {

double Outcomes(prometheus::Registry& registry, const std::string& status) {
  for (const auto& family : registry.Collect()) {
    if (family.name != "ilot_planning_outcomes_total") continue;
    for (const auto& m : family.metric) {
      for (const auto& l : m.label) {
        if (l.name == "status" && l.value == status) return m.counter.value;
      }
    }
  }
  return 0.0;
}

v1::PlanningStatus Status(PlanningServiceImpl& dut) {
  v1::PlanningStatus s;
  EXPECT_TRUE(dut.GetStatus(nullptr, nullptr, &s).ok());
  return s;
}

TEST(PlanningService, AnswersDuringAReplanAndANewerUpdateStopsIt) {
  auto robot = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  ASSERT_TRUE(robot.ok()) << robot.status();
  auto replanner = replan::Replanner::Create(*robot, {});
  ASSERT_TRUE(replanner.ok()) << replanner.status();
  const size_t cells = static_cast<size_t>(robot->CSpaceCells());
  prometheus::Registry registry;
  // No cspace service listens there: the subscription keeps retrying, the test offers states.
  rpc::Security insecure;
  insecure.insecure = true;
  auto credentials = rpc::Credentials::Load(insecure);
  ASSERT_TRUE(credentials.ok()) << credentials.status();
  PlanningServiceImpl dut(*robot, *std::move(replanner), "127.0.0.1:1", *credentials, registry);

  std::promise<void> entered, release;
  std::shared_future<void> released = release.get_future().share();
  int hooks = 0;  // replan thread only
  dut.SetBeforeReplanHookForTest([&] {
    if (++hooks == 1) {
      entered.set_value();
      released.wait();
    }
  });
  dut.OfferCSpaceForTest(std::vector<uint8_t>(cells, 0), std::vector<uint8_t>(cells, 0), 1);
  v1::RobotState state;
  state.add_positions(-1.0);
  state.add_positions(1.0);
  v1::SetRobotStateResponse state_resp;
  ASSERT_TRUE(dut.SetRobotState(nullptr, &state, &state_resp).ok());
  v1::SetGoalRequest goal;
  goal.mutable_joints()->add_values(1.0);
  goal.mutable_joints()->add_values(-1.0);
  v1::SetGoalResponse goal_resp;
  ASSERT_TRUE(dut.SetGoal(nullptr, &goal, &goal_resp).ok());

  // The replan thread is now inside a replan (held in the hook). The service answers.
  ASSERT_EQ(entered.get_future().wait_for(std::chrono::seconds(60)), std::future_status::ready);
  auto status = std::async(std::launch::async, [&] { return Status(dut); });
  ASSERT_EQ(status.wait_for(std::chrono::seconds(60)), std::future_status::ready)
      << "GetStatus blocked by a running replan";
  const v1::PlanningStatus during = status.get();
  EXPECT_TRUE(during.has_goal());
  EXPECT_TRUE(during.has_state());
  EXPECT_EQ(during.cspace_updates(), 1U);
  EXPECT_EQ(during.trajectories(), 0U);
  // So does SetGoal (same goal again) and a newer C-space state, which stops that replan.
  ASSERT_TRUE(dut.SetGoal(nullptr, &goal, &goal_resp).ok());
  dut.OfferCSpaceForTest(std::vector<uint8_t>(cells, 0), std::vector<uint8_t>(cells, 0), 2);
  release.set_value();

  // The stale replan stops unpublished; the next one, on the newest inputs, is published.
  for (int i = 0; i < 600 && Status(dut).trajectories() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const v1::PlanningStatus after = Status(dut);
  EXPECT_EQ(after.trajectories(), 1U);
  EXPECT_EQ(after.last_status(), v1::PLAN_STATUS_SUCCESS);
  EXPECT_EQ(after.cspace_updates(), 2U);
  EXPECT_EQ(Outcomes(registry, "STOPPED"), 1.0);
  EXPECT_EQ(Outcomes(registry, "SUCCESS"), 1.0);
  dut.Close();
}

// Joint values far outside the limits (1e300) in SetRobotState and non-finite or absurd
// Cartesian goals are INVALID_ARGUMENT naming the field (a NaN goal was NOT_FOUND from IK).
TEST(PlanningService, OutOfRangeStatesAndNonFiniteGoalsAreInvalidArguments) {
  auto robot = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  ASSERT_TRUE(robot.ok()) << robot.status();
  auto replanner = replan::Replanner::Create(*robot, {});
  ASSERT_TRUE(replanner.ok()) << replanner.status();
  prometheus::Registry registry;
  rpc::Security insecure;
  insecure.insecure = true;
  auto credentials = rpc::Credentials::Load(insecure);
  ASSERT_TRUE(credentials.ok()) << credentials.status();
  PlanningServiceImpl dut(*robot, *std::move(replanner), "127.0.0.1:1", *credentials, registry);
  auto state = [&](double q0) {
    v1::RobotState s;
    s.add_positions(q0);
    s.add_positions(0.0);
    v1::SetRobotStateResponse r;
    return dut.SetRobotState(nullptr, &s, &r);
  };
  const robot::Joint& j0 = robot->joints()[0];
  for (double bad : {1e300, -1e300, j0.max + 0.2 * (j0.max - j0.min),
                     std::numeric_limits<double>::quiet_NaN()}) {
    const grpc::Status st = state(bad);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad;
    EXPECT_NE(st.error_message().find("state joint " + j0.name), std::string::npos)
        << st.error_message();
  }
  EXPECT_FALSE(Status(dut).has_state());
  EXPECT_TRUE(state(j0.max).ok());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [x, y, z, field] : std::vector<std::tuple<double, double, double, std::string>>{
           {nan, 0, 0, "position_m.x"},
           {0, inf, 0, "position_m.y"},
           {0, 0, -inf, "position_m.z"},
           {0, 1e300, 0, "position_m.y"}}) {
    v1::SetGoalRequest goal;
    goal.mutable_position_m()->set_x(x);
    goal.mutable_position_m()->set_y(y);
    goal.mutable_position_m()->set_z(z);
    v1::SetGoalResponse resp;
    const grpc::Status st = dut.SetGoal(nullptr, &goal, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << field;
    EXPECT_NE(st.error_message().find(field), std::string::npos) << st.error_message();
  }
  EXPECT_FALSE(Status(dut).has_goal());
  dut.Close();
}

// A cspace service that answers GetInfo with `info` and streams one empty update of `dims`.
class FakeCSpace final : public v1::CSpaceService::Service {
 public:
  v1::CSpaceInfo info;
  std::vector<uint32_t> dims;
  grpc::Status GetInfo(grpc::ServerContext*, const v1::GetCSpaceInfoRequest*,
                       v1::CSpaceInfo* resp) override {
    *resp = info;
    return grpc::Status::OK;
  }
  grpc::Status Subscribe(grpc::ServerContext* ctx, const v1::SubscribeCSpaceRequest*,
                         grpc::ServerWriter<v1::CSpaceUpdate>* writer) override {
    v1::CSpaceUpdate u;
    u.mutable_header()->set_sequence(1);
    uint32_t n = 1;
    for (uint32_t d : dims) {
      u.add_dims(d);
      n *= d;
    }
    u.add_obstacle_runs(0);  // run-length: n free C-cells
    u.add_obstacle_runs(n);
    u.add_human_runs(0);
    u.add_human_runs(n);
    writer->Write(u);
    while (!ctx->IsCancelled()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return grpc::Status::OK;
  }
};

// planning against a cspace service of another robot, other C-space dims or another LUT than
// --lut-hash: not used (no C-space update taken), cspace_error says why, health NOT_SERVING;
// against the right one: used, SERVING.
TEST(PlanningService, RefusesAnotherRobotsCSpaceAndIsNotServing) {
  auto robot = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  ASSERT_TRUE(robot.ok()) << robot.status();
  std::vector<uint32_t> dims;
  for (int d : robot->CSpaceDims()) dims.push_back(static_cast<uint32_t>(d));
  ASSERT_EQ(dims.size(), 2u);
  ASSERT_NE(dims[0], dims[1]);
  const std::string hash(64, 'a');
  v1::CSpaceInfo right;
  right.set_robot(robot->name());
  right.set_lut_content_hash(hash);
  for (uint32_t d : dims) right.add_dims(d);
  v1::CSpaceInfo other_robot = right, same_product = right, bad_hash = right;
  other_robot.set_robot("ur5e");
  same_product.clear_dims();  // the same number of C-cells (what was checked before), other axes
  same_product.add_dims(dims[1]);
  same_product.add_dims(dims[0]);
  bad_hash.set_lut_content_hash("");
  struct Case {
    std::string name;
    v1::CSpaceInfo info;
    std::string expected_hash, error;
  };
  const std::vector<Case> cases = {
      {"other robot", other_robot, "", "robot 'ur5e'"},
      {"other dims", same_product, "", "C-space dims"},
      {"other LUT", right, std::string(64, 'b'), "planning expects " + std::string(64, 'b')},
      {"no hash", bad_hash, "", "not 64 hex digits"},
      {"right", right, hash, ""},
  };
  rpc::Security insecure;
  insecure.insecure = true;
  auto credentials = rpc::Credentials::Load(insecure);
  ASSERT_TRUE(credentials.ok()) << credentials.status();
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    FakeCSpace fake;
    fake.info = c.info;
    fake.dims = dims;  // the stream's updates are the robot's: only the info differs
    builder.RegisterService(&fake);
    auto cspace = builder.BuildAndStart();
    ASSERT_NE(cspace, nullptr);
    auto replanner = replan::Replanner::Create(*robot, {});
    ASSERT_TRUE(replanner.ok()) << replanner.status();
    prometheus::Registry registry;
    PlanningServiceImpl dut(*robot, *std::move(replanner), "127.0.0.1:" + std::to_string(port),
                            *credentials, registry, util::RealClock::Instance(), c.expected_hash);
    // main passes the verdict to its server's health (rpc::Server::SetServing).
    std::atomic<int> serving_calls{0};
    std::atomic<bool> health{false};
    dut.SetHealthListener([&](bool serving) {
      health.store(serving);
      ++serving_calls;
    });
    auto serving = [&] {
      EXPECT_GE(serving_calls.load(), 1);
      return health.load();
    };
    v1::PlanningStatus s = Status(dut);
    for (int i = 0; i < 600 && s.cspace_error().empty() && s.cspace_updates() == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      s = Status(dut);
    }
    if (c.error.empty()) {
      EXPECT_EQ(s.cspace_error(), "");
      EXPECT_EQ(s.cspace_updates(), 1u);
      EXPECT_TRUE(s.cspace_connected());
      EXPECT_TRUE(serving());
    } else {
      EXPECT_NE(s.cspace_error().find(c.error), std::string::npos) << s.cspace_error();
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      s = Status(dut);
      EXPECT_EQ(s.cspace_updates(), 0u);
      EXPECT_FALSE(s.cspace_connected());
      EXPECT_FALSE(serving());
    }
    dut.Close();
    cspace->Shutdown(std::chrono::system_clock::now());
  }
}

}  // namespace
}  // namespace ilot::planningsvc
