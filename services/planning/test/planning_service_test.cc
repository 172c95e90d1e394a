// The planning service's locking: it keeps answering while a replan runs (the replan holds no
// service lock), and a newer C-space update stops the running, now stale, replan, which is then
// not published. In-process, without a cspace service: C-space states are offered directly.
#include "planning_service.h"

#include <chrono>
#include <future>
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

}  // namespace
}  // namespace ilot::planningsvc
