// The planning service's checks of the cspace service it connects to (robot, C-space dims, LUT
// content hash: another is not used and planning is NOT_SERVING), against fake cspace services.
// The planning service's locking: it keeps answering while a replan runs (the replan holds no
// service lock), and a newer C-space update stops the running, now stale, replan, which is then
// not published. In-process, without a cspace service: C-space states are offered directly.
#include "planning_service.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <memory>
#include <optional>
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

// The SCARA's planning service, insecure, with no cspace service behind it (its subscription
// keeps retrying; the tests offer C-space states).
struct ScaraPlanning {
  std::optional<robot::RobotModel> robot;
  prometheus::Registry registry;
  std::unique_ptr<PlanningServiceImpl> dut;
  ScaraPlanning() {
    auto r = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
    EXPECT_TRUE(r.ok()) << r.status();
    auto replanner = replan::Replanner::Create(*r, {});
    EXPECT_TRUE(replanner.ok()) << replanner.status();
    rpc::Security insecure;
    insecure.insecure = true;
    auto credentials = rpc::Credentials::Load(insecure);
    EXPECT_TRUE(credentials.ok()) << credentials.status();
    robot = *r;
    dut = std::make_unique<PlanningServiceImpl>(*std::move(r), *std::move(replanner), "127.0.0.1:1",
                                                *credentials, registry);
  }
};

// The SCARA's state (-1, 1) rad and goal (1, -1) rad: the first replan follows.
void StateAndGoal(PlanningServiceImpl& dut) {
  v1::RobotState state;
  state.add_positions(-1.0);
  state.add_positions(1.0);
  v1::SetRobotStateResponse sr;
  ASSERT_TRUE(dut.SetRobotState(nullptr, &state, &sr).ok());
  v1::SetGoalRequest goal;
  goal.mutable_joints()->add_values(1.0);
  goal.mutable_joints()->add_values(-1.0);
  v1::SetGoalResponse gr;
  ASSERT_TRUE(dut.SetGoal(nullptr, &goal, &gr).ok());
}

TEST(PlanningService, AnswersDuringAReplanAndANewerUpdateStopsIt) {
  ScaraPlanning cell;
  PlanningServiceImpl& dut = *cell.dut;
  prometheus::Registry& registry = cell.registry;
  const size_t cells = static_cast<size_t>(cell.robot->CSpaceCells());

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
  ASSERT_NO_FATAL_FAILURE(StateAndGoal(dut));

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
  ASSERT_NO_FATAL_FAILURE(StateAndGoal(dut));  // the same goal again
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
  ScaraPlanning cell;
  const auto& robot = cell.robot;
  PlanningServiceImpl& dut = *cell.dut;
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

// Perception's grid for the exact checks (FollowGrid's deltas): refused whole, with the field
// named, when malformed; and once a grid and a robot state with every joint are there, a start
// whose C-cell is a C-obstacle but which nothing is near is connected instead of refused.
TEST(PlanningService, WithAGridAndTheWholeJointStateAStartInACObstacleIsConnected) {
  ScaraPlanning cell;
  const auto& robot = cell.robot;
  PlanningServiceImpl& dut = *cell.dut;

  // Malformed grid deltas.
  v1::GridDelta snap;
  snap.set_snapshot(true);
  auto* g = snap.mutable_grid();
  g->mutable_origin_m()->set_x(-1.0);
  g->mutable_origin_m()->set_y(-1.0);
  g->mutable_origin_m()->set_z(-0.5);
  g->set_cell_m(0.1);
  g->set_nx(20);
  g->set_ny(20);
  g->set_nz(10);
  auto refused = [&](const v1::GridDelta& d, const std::string& field) {
    const absl::Status st = dut.OfferGrid(d);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << field;
    EXPECT_NE(st.message().find(field), std::string::npos) << st.message();
  };
  v1::GridDelta early;
  early.add_cells(0);
  early.set_labels(std::string(1, '\0'));
  refused(early, "snapshot");
  v1::GridDelta bad = snap;
  bad.mutable_grid()->set_cell_m(std::numeric_limits<double>::quiet_NaN());
  refused(bad, "grid.cell_m");
  bad = snap;
  bad.mutable_grid()->set_nz(0);
  refused(bad, "grid.nz");
  bad = snap;
  bad.add_cells(20 * 20 * 10);
  bad.set_labels(std::string(1, '\0'));
  refused(bad, "cells[0]");
  bad = snap;
  bad.add_cells(0);
  bad.set_labels(std::string(1, static_cast<char>(200)));
  refused(bad, "labels[0]");
  ASSERT_TRUE(dut.OfferGrid(snap).ok());  // every cell free
  v1::GridDelta other;
  *other.mutable_grid() = snap.grid();
  other.mutable_grid()->set_nx(21);
  refused(other, "differs from its snapshot");

  // Every joint: the right count, finite, within the limits.
  const Eigen::VectorXd start = (Eigen::VectorXd(2) << -1.0, 1.0).finished();
  v1::RobotState state;
  for (int i = 0; i < 2; ++i) state.add_positions(start[i]);
  v1::SetRobotStateResponse sr;
  v1::RobotState wrong = state;
  wrong.add_all_positions_rad_or_m(0.0);
  if (robot->joints().size() == 1) wrong.add_all_positions_rad_or_m(0.0);
  EXPECT_EQ(dut.SetRobotState(nullptr, &wrong, &sr).error_code(), grpc::INVALID_ARGUMENT);
  wrong = state;
  for (size_t j = 0; j < robot->joints().size(); ++j)
    wrong.add_all_positions_rad_or_m(std::numeric_limits<double>::quiet_NaN());
  const grpc::Status nan = dut.SetRobotState(nullptr, &wrong, &sr);
  EXPECT_EQ(nan.error_code(), grpc::INVALID_ARGUMENT);
  EXPECT_NE(nan.error_message().find("all_positions_rad_or_m"), std::string::npos);

  // The start's C-cell and its neighbours are C-obstacles; nothing is near in the grid.
  const auto dims = robot->CSpaceDims();
  std::vector<uint8_t> obstacle(static_cast<size_t>(robot->CSpaceCells()), 0);
  const auto& ax = robot->axes();
  const int si = static_cast<int>(std::floor((start[0] - ax[0].min) / ax[0].step));
  const int sj = static_cast<int>(std::floor((start[1] - ax[1].min) / ax[1].step));
  for (int i = si - 1; i <= si + 1; ++i)
    for (int j = sj - 1; j <= sj + 1; ++j) obstacle[static_cast<size_t>(i * dims[1] + j)] = 1;
  const std::vector<uint8_t> none(obstacle.size(), 0);
  auto replanned = [&](uint64_t n) {
    for (int i = 0; i < 600 && Status(dut).trajectories() < n; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    return Status(dut);
  };
  // Planning joints only: no exact checks, refused.
  dut.OfferCSpaceForTest(obstacle, none, 1);
  ASSERT_NO_FATAL_FAILURE(StateAndGoal(dut));  // the start is (-1, 1)
  v1::PlanningStatus s = replanned(1);
  ASSERT_GE(s.trajectories(), 1U);
  EXPECT_EQ(s.last_status(), v1::PLAN_STATUS_START_IN_COLLISION);
  EXPECT_FALSE(s.exact_checks());
  // Every joint: connected.
  for (size_t j = 0; j < robot->joints().size(); ++j)
    state.add_all_positions_rad_or_m(j < 2 ? start[static_cast<int>(j)] : 0.0);
  ASSERT_TRUE(dut.SetRobotState(nullptr, &state, &sr).ok());
  const uint64_t before = s.trajectories();
  dut.OfferCSpaceForTest(obstacle, none, 2);
  s = replanned(before + 1);
  ASSERT_GT(s.trajectories(), before);
  EXPECT_EQ(s.last_status(), v1::PLAN_STATUS_SUCCESS);
  EXPECT_TRUE(s.exact_checks());
}

// A replan right after a stopped one is not stopped by a newer C-space update (replans slower
// than the update period would never be published otherwise); the update is planned next.
TEST(PlanningService, AReplanAfterAStoppedOneFinishes) {
  ScaraPlanning cell;
  PlanningServiceImpl& dut = *cell.dut;
  const size_t cells = static_cast<size_t>(cell.robot->CSpaceCells());
  std::promise<void> entered1, entered2, release1, release2;
  std::shared_future<void> released1 = release1.get_future().share();
  std::shared_future<void> released2 = release2.get_future().share();
  int hooks = 0;  // replan thread only
  dut.SetBeforeReplanHookForTest([&] {
    ++hooks;
    if (hooks == 1) {
      entered1.set_value();
      released1.wait();
    } else if (hooks == 2) {
      entered2.set_value();
      released2.wait();
    }
  });
  const std::vector<uint8_t> none(cells, 0);
  dut.OfferCSpaceForTest(none, none, 1);
  ASSERT_NO_FATAL_FAILURE(StateAndGoal(dut));
  // Replan 1 is held; a newer update stops it.
  ASSERT_EQ(entered1.get_future().wait_for(std::chrono::seconds(60)), std::future_status::ready);
  dut.OfferCSpaceForTest(none, none, 2);
  release1.set_value();
  // Replan 2 (after the stop) is held; a newer update does not stop it.
  ASSERT_EQ(entered2.get_future().wait_for(std::chrono::seconds(60)), std::future_status::ready);
  dut.OfferCSpaceForTest(none, none, 3);
  release2.set_value();
  for (int i = 0; i < 600 && Status(dut).trajectories() < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_GE(Status(dut).trajectories(), 2U);  // replan 2, then replan 3 on update 3
  EXPECT_EQ(Outcomes(cell.registry, "STOPPED"), 1.0);
}

}  // namespace
}  // namespace ilot::planningsvc
