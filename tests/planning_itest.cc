// cspace -> planning as real processes: a goal gives a trajectory to it; an obstacle put on the
// path arrives through the C-space stream and the next trajectory goes around it (positive
// clearance everywhere), carrying the sensor frame's timestamp; bad goals are refused; a
// Cartesian goal is resolved by IK.
#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>

#include "ilot/lut/lut_file.h"
#include "ilot/rpc/client.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180;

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
  ASSERT_TRUE(robot.ok());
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
  auto pstub = v1::PlanningService::NewStub(rpc::MakeChannel(planning.address()));
  auto cstub = v1::CSpaceService::NewStub(rpc::MakeChannel(cspace.address()));

  grpc::ClientContext tctx;
  auto trajectories = pstub->Trajectories(&tctx, {});
  const std::vector<double> start = {-90 * kDeg, 60 * kDeg}, goal = {90 * kDeg, -60 * kDeg};
  {
    grpc::ClientContext ctx;
    v1::RobotState s;
    for (double v : start) s.add_positions(v);
    v1::SetRobotStateResponse r;
    ASSERT_TRUE(pstub->SetRobotState(&ctx, s, &r).ok());
  }
  {
    grpc::ClientContext ctx;
    v1::SetGoalRequest req;
    for (double v : goal) req.mutable_joints()->add_values(v);
    v1::SetGoalResponse r;
    ASSERT_TRUE(pstub->SetGoal(&ctx, req, &r).ok());
  }
  const v1::Trajectory first = NextWith(*trajectories, 1);
  ASSERT_EQ(first.status(), "SUCCESS") << first.reason();
  ASSERT_GE(first.waypoints_size(), 3);
  EXPECT_NEAR(first.waypoints(first.waypoints_size() - 1).q(0), goal[0], 1e-9);

  // Put an obstacle where the arm passes half-way along the first trajectory.
  const auto& mid = first.waypoints(first.waypoints_size() / 2);
  const Eigen::Vector3d elbow_tip =
      robot->Forward(robot->FullConfig(std::vector<double>{mid.q(0), mid.q(1)}))[2].translation();
  const auto cell = g.CellOf(elbow_tip);
  ASSERT_TRUE(cell.has_value());
  grpc::ClientContext pctx;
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
  ASSERT_EQ(second.status(), "SUCCESS") << second.reason();
  EXPECT_EQ(second.header().source_time_unix_ns(), 4242);
  EXPECT_GT(second.header().sequence(), first.header().sequence());
  for (const auto& w : second.waypoints()) EXPECT_GT(w.clearance_cells(), 0.0);
  EXPECT_GT(second.total_ms(), 0.0);

  // Bad goal: refused with a reason. Cartesian goal: resolved by IK.
  {
    grpc::ClientContext ctx;
    v1::SetGoalRequest req;
    req.mutable_joints()->add_values(0.1);
    v1::SetGoalResponse r;
    const auto st = pstub->SetGoal(&ctx, req, &r);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    grpc::ClientContext ctx;
    v1::SetGoalRequest req;
    req.mutable_position_m()->set_x(0.35);
    req.mutable_position_m()->set_y(0.25);
    req.mutable_position_m()->set_z(-0.18);
    v1::SetGoalResponse r;
    const auto st = pstub->SetGoal(&ctx, req, &r);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(r.goal_size(), 2);
  }
  grpc::ClientContext sctx;
  v1::PlanningStatus status;
  ASSERT_TRUE(pstub->GetStatus(&sctx, {}, &status).ok());
  EXPECT_TRUE(status.cspace_connected());
  EXPECT_GE(status.trajectories(), 2u);
  tctx.TryCancel();
  pctx.TryCancel();
  EXPECT_EQ(planning.Stop(SIGTERM), 0);
  EXPECT_EQ(cspace.Stop(SIGTERM), 0);
}

}  // namespace
}  // namespace ilot
