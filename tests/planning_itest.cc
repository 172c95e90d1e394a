// cspace -> planning as real processes: a goal gives a trajectory to it; an obstacle put on the
// path arrives through the C-space stream and the next trajectory goes around it (no point of it
// in the obstacle's C-obstacle, read from the LUT here; positive clearance everywhere), carrying
// the sensor frame's timestamp; bad goals are refused; a Cartesian goal is resolved by IK to a
// configuration whose tool point is at the target.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/lut/lut_file.h"
#include "ilot/robot/inverse_kinematics.h"
#include "ilot/rpc/client.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180;
constexpr auto kCallTimeout = std::chrono::seconds(10);
constexpr auto kStreamTimeout = std::chrono::seconds(120);

// Flat C-cell of planning configuration q (last axis fastest, as the LUT and the C-space stream).
uint32_t CCellOf(const robot::RobotModel& robot, const std::vector<double>& q) {
  uint32_t cell = 0;
  for (size_t a = 0; a < robot.axes().size(); ++a) {
    const robot::CSpaceAxis& ax = robot.axes()[a];
    const int i =
        std::clamp(static_cast<int>(std::floor((q[a] - ax.min) / ax.step)), 0, ax.cells - 1);
    cell = cell * static_cast<uint32_t>(ax.cells) + static_cast<uint32_t>(i);
  }
  return cell;
}

// The C-cells the trajectory passes through, following it between waypoints (linear in joint
// space, as a controller does) in steps of at most a quarter cell.
std::set<uint32_t> CellsAlong(const robot::RobotModel& robot, const v1::Trajectory& t) {
  std::set<uint32_t> cells;
  double min_step = std::numeric_limits<double>::infinity();
  for (const robot::CSpaceAxis& ax : robot.axes()) min_step = std::min(min_step, ax.step);
  for (int w = 0; w < t.waypoints_size(); ++w) {
    const auto& b = t.waypoints(w);
    const auto& a = t.waypoints(std::max(w - 1, 0));
    double span = 0;
    for (int j = 0; j < b.q_size(); ++j) span = std::max(span, std::abs(b.q(j) - a.q(j)));
    const int n = std::max(1, static_cast<int>(std::ceil(span / (0.25 * min_step))));
    for (int k = 1; k <= n; ++k) {
      std::vector<double> q(static_cast<size_t>(b.q_size()));
      for (int j = 0; j < b.q_size(); ++j)
        q[static_cast<size_t>(j)] = a.q(j) + (b.q(j) - a.q(j)) * k / n;
      cells.insert(CCellOf(robot, q));
    }
  }
  return cells;
}

v1::Trajectory NextWith(grpc::ClientReader<v1::Trajectory>& reader, uint64_t min_cspace_seq) {
  v1::Trajectory t;
  while (reader.Read(&t)) {
    if (t.cspace_sequence() >= min_cspace_seq) return t;
  }
  ADD_FAILURE() << "trajectory stream ended";
  return t;
}

TEST(Planning, ReplansAroundNewObstaclesFromTheCSpaceStream) {
  const auto dir =
      fs::temp_directory_path() / ("ilot_planning_itest_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto robot = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  ASSERT_TRUE(robot.ok()) << robot.status();
  const grid::WorkspaceGrid g{{-0.6, -0.6, -0.2}, 0.05, {24, 24, 8}};
  lut::BuildOptions o;
  o.grid = g;
  const std::string lut_path = (dir / "scara.lut").string();
  ASSERT_TRUE(lut::BuildLut(*robot, o, lut_path).ok());

  testing::ServiceProcess cspace(ILOT_BIN_DIR "/cspace", {"--lut", lut_path});
  ASSERT_TRUE(cspace.Start()) << cspace.log();
  testing::ServiceProcess planning(
      ILOT_BIN_DIR "/planning",
      {"--robot", "robots/abb-irb910sc-2d.yaml", "--cspace", cspace.address()});
  ASSERT_TRUE(planning.Start()) << planning.log();
  // As a service (SetRobotState is for ilot's own services: the controller side).
  auto pstub = v1::PlanningService::NewStub(testing::Channel(planning.address(), "mission"));
  auto cstub = v1::CSpaceService::NewStub(testing::Channel(cspace.address()));

  grpc::ClientContext tctx;
  rpc::SetDeadline(tctx, kStreamTimeout);
  auto trajectories = pstub->Trajectories(&tctx, {});
  const std::vector<double> start = {-90 * kDeg, 60 * kDeg}, goal = {90 * kDeg, -60 * kDeg};
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, kCallTimeout);
    v1::RobotState s;
    for (double v : start) s.add_positions(v);
    v1::SetRobotStateResponse r;
    ASSERT_TRUE(pstub->SetRobotState(&ctx, s, &r).ok());
  }
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, kCallTimeout);
    v1::SetGoalRequest req;
    for (double v : goal) req.mutable_joints()->add_values(v);
    v1::SetGoalResponse r;
    ASSERT_TRUE(pstub->SetGoal(&ctx, req, &r).ok());
  }
  const v1::Trajectory first = NextWith(*trajectories, 1);
  ASSERT_EQ(first.status(), v1::PLAN_STATUS_SUCCESS) << first.reason();
  ASSERT_GE(first.waypoints_size(), 3);
  EXPECT_NEAR(first.waypoints(first.waypoints_size() - 1).q(0), goal[0], 1e-9);

  // Put an obstacle where the arm passes half-way along the first trajectory.
  const auto& mid = first.waypoints(first.waypoints_size() / 2);
  const Eigen::Vector3d elbow_tip =
      robot->Forward(robot->FullConfig(std::vector<double>{mid.q(0), mid.q(1)}))[2].translation();
  const auto cell = g.CellOf(elbow_tip);
  ASSERT_TRUE(cell.has_value());
  // The obstacle's C-obstacle, from the LUT the cspace service serves.
  auto lut = lut::LutFile::Open(lut_path);
  ASSERT_TRUE(lut.ok()) << lut.status();
  std::set<uint32_t> c_obstacle;
  lut->ForEachRun(static_cast<uint64_t>(*cell), [&](uint32_t run, uint32_t len) {
    for (uint32_t c = run; c < run + len; ++c) c_obstacle.insert(c);
  });
  ASSERT_TRUE(c_obstacle.count(CCellOf(*robot, {mid.q(0), mid.q(1)})))
      << "the first trajectory must cross the obstacle, or avoiding it proves nothing";
  grpc::ClientContext pctx;
  rpc::SetDeadline(pctx, kStreamTimeout);
  auto project = cstub->Project(&pctx);
  v1::GridDelta d;
  d.mutable_header()->set_sequence(1);
  d.mutable_header()->set_source_time_unix_ns(4242);
  d.add_cells(static_cast<uint32_t>(*cell));
  d.mutable_labels()->push_back(static_cast<char>(v1::CELL_LABEL_OBSTACLE));
  ASSERT_TRUE(project->Write(d));
  v1::CSpaceUpdate cu;
  ASSERT_TRUE(project->Read(&cu));
  ASSERT_GT(cu.obstacle_runs_size(), 0);
  const v1::Trajectory second = NextWith(*trajectories, cu.header().sequence());
  ASSERT_EQ(second.status(), v1::PLAN_STATUS_SUCCESS) << second.reason();
  EXPECT_EQ(second.header().source_time_unix_ns(), 4242);
  EXPECT_GT(second.header().sequence(), first.header().sequence());
  ASSERT_GE(second.waypoints_size(), 2);
  EXPECT_NEAR(second.waypoints(0).q(0), start[0], 1e-9);
  EXPECT_NEAR(second.waypoints(0).q(1), start[1], 1e-9);
  EXPECT_NEAR(second.waypoints(second.waypoints_size() - 1).q(0), goal[0], 1e-9);
  EXPECT_NEAR(second.waypoints(second.waypoints_size() - 1).q(1), goal[1], 1e-9);
  for (const uint32_t c : CellsAlong(*robot, second)) {
    EXPECT_EQ(c_obstacle.count(c), 0U)
        << "the new trajectory passes through C-cell " << c << " of the obstacle";
  }
  for (const auto& w : second.waypoints()) EXPECT_GT(w.clearance_cells(), 0.0);
  EXPECT_GT(second.total_ms(), 0.0);

  // Bad goal: refused with a reason. Cartesian goal: resolved by IK.
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, kCallTimeout);
    v1::SetGoalRequest req;
    req.mutable_joints()->add_values(0.1);
    v1::SetGoalResponse r;
    const auto st = pstub->SetGoal(&ctx, req, &r);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, kCallTimeout);
    v1::SetGoalRequest req;
    const Eigen::Vector3d target_0(0.35, 0.25, -0.18);
    req.mutable_position_m()->set_x(target_0.x());
    req.mutable_position_m()->set_y(target_0.y());
    req.mutable_position_m()->set_z(target_0.z());
    v1::SetGoalResponse r;
    const auto st = pstub->SetGoal(&ctx, req, &r);
    ASSERT_TRUE(st.ok()) << st.error_message();
    ASSERT_EQ(r.goal_size(), 2);
    const std::vector<double> q(r.goal().begin(), r.goal().end());
    for (size_t i = 0; i < q.size(); ++i) {
      const robot::Joint& j = robot->joints()[i];
      EXPECT_GE(q[i], j.min);
      EXPECT_LE(q[i], j.max);
    }
    // Forward kinematics of the resolved goal puts the tool point on the target.
    EXPECT_LT((robot::ToolPoint(*robot, q) - target_0).norm(), 1e-3)
        << "tool point " << robot::ToolPoint(*robot, q).transpose();
  }
  // last_status is the status of the latest trajectory (the IK goal's). Replans run on their
  // own thread, so a newer trajectory may follow the status read: read both until they agree.
  v1::PlanningStatus status;
  v1::Trajectory latest;
  for (int attempt = 0; attempt < 50; ++attempt) {
    grpc::ClientContext sctx;
    rpc::SetDeadline(sctx, kCallTimeout);
    ASSERT_TRUE(pstub->GetStatus(&sctx, {}, &status).ok());
    while (latest.header().sequence() < status.trajectories() && trajectories->Read(&latest)) {
    }
    if (latest.header().sequence() == status.trajectories()) break;
  }
  EXPECT_TRUE(status.cspace_connected());
  EXPECT_GE(status.trajectories(), 2u);
  ASSERT_EQ(latest.header().sequence(), status.trajectories());
  EXPECT_EQ(status.last_status(), latest.status());
  EXPECT_NE(status.last_status(), v1::PLAN_STATUS_UNSPECIFIED);
  tctx.TryCancel();
  pctx.TryCancel();
  EXPECT_EQ(planning.Stop(SIGTERM), 0);
  EXPECT_EQ(cspace.Stop(SIGTERM), 0);
}

// planning against a cspace service that serves another robot's LUT (the 2-D SCARA's for the
// 3-D SCARA): its health turns NOT_SERVING and GetStatus says why; it takes no C-space update.
TEST(Planning, IsNotServingAgainstAnotherRobotsCSpace) {
  const auto dir =
      fs::temp_directory_path() / ("ilot_planning_itest_wrong_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto robot = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  ASSERT_TRUE(robot.ok()) << robot.status();
  lut::BuildOptions o;
  o.grid = {{-0.6, -0.6, -0.2}, 0.1, {12, 12, 4}};
  const std::string lut_path = (dir / "scara-2d.lut").string();
  ASSERT_TRUE(lut::BuildLut(*robot, o, lut_path).ok());
  testing::ServiceProcess cspace(ILOT_BIN_DIR "/cspace", {"--lut", lut_path});
  ASSERT_TRUE(cspace.Start()) << cspace.log();
  // Spawned by hand: ServiceProcess::Start waits for SERVING, which this planning leaves.
  int port = 0, metrics_port = 0;
  ASSERT_TRUE(testing::FreePorts(&port, &metrics_port));
  const std::string address = "127.0.0.1:" + std::to_string(port);
  util::SpawnOptions so;
  so.err = util::Stream::kNull;
  auto planning = util::Subprocess::Spawn(
      {ILOT_BIN_DIR "/planning", "--robot", "robots/abb-irb910sc-3d.yaml", "--cspace",
       cspace.address(), "--listen", address, "--metrics-listen",
       "127.0.0.1:" + std::to_string(metrics_port), "--tls-dir", testing::TlsDir()},
      so);
  ASSERT_TRUE(planning.ok()) << planning.status();
  auto health = grpc::health::v1::Health::NewStub(testing::Channel(address));
  auto pstub = v1::PlanningService::NewStub(testing::Channel(address, "mission"));
  grpc::health::v1::HealthCheckResponse::ServingStatus seen =
      grpc::health::v1::HealthCheckResponse::UNKNOWN;
  v1::PlanningStatus status;
  for (int i = 0; i < 300; ++i) {  // up to 30 s
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    grpc::ClientContext hctx;
    rpc::SetDeadline(hctx, std::chrono::seconds(2));
    grpc::health::v1::HealthCheckRequest req;
    req.set_service("ilot.v1.PlanningService");
    grpc::health::v1::HealthCheckResponse resp;
    if (!health->Check(&hctx, req, &resp).ok()) continue;
    seen = resp.status();
    grpc::ClientContext sctx;
    rpc::SetDeadline(sctx, kCallTimeout);
    ASSERT_TRUE(pstub->GetStatus(&sctx, {}, &status).ok());
    if (seen == grpc::health::v1::HealthCheckResponse::NOT_SERVING) break;
  }
  EXPECT_EQ(seen, grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  EXPECT_NE(status.cspace_error().find("robot 'abb-irb910sc-2d'"), std::string::npos)
      << status.cspace_error();
  EXPECT_FALSE(status.cspace_connected());
  EXPECT_EQ(status.cspace_updates(), 0u);
  ASSERT_TRUE(planning->Kill(SIGTERM));
  EXPECT_EQ(planning->Wait().exit_code(), 0);
  EXPECT_EQ(cspace.Stop(SIGTERM), 0);
}

}  // namespace
}  // namespace ilot
