// The cell's streams wired between the real services, with no forwarder in the test: ilot-sim
// (unsupervised) -> perception --sim -> cspace --perception -> planning --cspace. The test only
// sets planning's robot state and goal and watches: planning's trajectories carry, as their
// header's source time, the source time of a frame the simulator published (read by an observer
// subscribed to the simulator's Sensors stream beside perception), and every stage counted its
// inputs. scara-table with a coarse version of its grid (5 cm), so the LUT builds in seconds.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <set>
#include <thread>

#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/lut_file.h"
#include "ilot/robot/robot_model.h"
#include "ilot/rpc/client.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/perception.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"
#include "ilot/v1/sim.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::seconds;
constexpr double kDeg = std::numbers::pi / 180;
constexpr char kScenario[] = "scenarios/scara-table.yaml";
// scara-table's grid (64 x 64 x 36 of 2.5 cm from (-0.6, -0.7, -0.25) in the base frame) at 5 cm.
constexpr char kCoarseGrid[] = "-0.6,-0.7,-0.25,0.05,32,32,18";
constexpr char kPlanningRobot[] = "robots/abb-irb910sc-2d.yaml";

std::string BuildCoarseScaraLut() {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("ilot_cell_wiring_itest_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto robot = robot::RobotModel::Load(kPlanningRobot);
  EXPECT_TRUE(robot.ok()) << robot.status();
  auto grid = grid::ParseGrid(kCoarseGrid);
  EXPECT_TRUE(grid.ok()) << grid.status();
  if (!robot.ok() || !grid.ok()) return "";
  lut::BuildOptions o;
  o.grid = *grid;
  const std::string path = (dir / "scara-coarse.lut").string();
  const auto st = lut::BuildLut(*robot, o, path);
  EXPECT_TRUE(st.ok()) << st.status();
  return st.ok() ? path : "";
}

// Source times of the depth frames and scans the simulator published (RGB fuses into nothing).
struct FrameLog {
  std::mutex mu;
  std::set<int64_t> source_times;
  uint64_t messages = 0;
  /// Whether the observer saw a frame stamped `t`; waits a little for it (the observer reads
  /// the same fan-out as perception, concurrently).
  bool Has(int64_t t) {
    for (int i = 0; i < 100; ++i) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (source_times.count(t) > 0) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  std::string Near(int64_t t) {
    std::lock_guard<std::mutex> lock(mu);
    auto it = source_times.lower_bound(t);
    std::string out;
    if (it != source_times.begin()) out += std::to_string(*std::prev(it)) + " ";
    if (it != source_times.end()) out += std::to_string(*it);
    return out + " (" + std::to_string(source_times.size()) + " frames)";
  }
};

TEST(CellWiring, TrajectoriesComeFromSimulatorFramesWithNoForwarder) {
  const std::string lut_path = BuildCoarseScaraLut();
  ASSERT_FALSE(lut_path.empty());
  testing::ServiceProcess sim(ILOT_BIN_DIR "/ilot-sim",
                              {"--scenario", kScenario, "--supervisor-deadline-ms", "0"});
  ASSERT_TRUE(sim.Start()) << sim.log();

  // The observer: the simulator fans out to every subscriber, so it sees what perception sees.
  FrameLog frames;
  grpc::ClientContext sensors_ctx;
  auto sstub = v1::SimService::NewStub(testing::Channel(sim.address()));
  auto sensors = sstub->Sensors(&sensors_ctx, {});
  std::thread observer([&] {
    v1::SensorInput in;
    while (sensors->Read(&in)) {
      std::lock_guard<std::mutex> lock(frames.mu);
      ++frames.messages;
      if (in.has_frame() && !in.frame().has_rgb()) {
        frames.source_times.insert(in.frame().header().source_time_unix_ns());
      }
    }
  });
  struct StopObserver {
    grpc::ClientContext& ctx;
    std::thread& t;
    ~StopObserver() {
      ctx.TryCancel();
      if (t.joinable()) t.join();
    }
  } stop_observer{sensors_ctx, observer};

  testing::ServiceProcess perception(
      ILOT_BIN_DIR "/perception",
      {"--scenario", kScenario, "--grid", kCoarseGrid, "--sim", sim.address()});
  ASSERT_TRUE(perception.Start()) << perception.log();
  testing::ServiceProcess cspace(ILOT_BIN_DIR "/cspace",
                                 {"--lut", lut_path, "--perception", perception.address()});
  ASSERT_TRUE(cspace.Start()) << cspace.log();
  testing::ServiceProcess planning(ILOT_BIN_DIR "/planning",
                                   {"--robot", kPlanningRobot, "--cspace", cspace.address()});
  ASSERT_TRUE(planning.Start()) << planning.log();

  // The only calls the test makes into the pipeline: where the robot is and where it goes
  // (scara-table's stations pick and place).
  auto pstub = v1::PlanningService::NewStub(testing::Channel(planning.address(), "mission"));
  grpc::ClientContext tctx;
  rpc::SetDeadline(tctx, seconds(120));
  auto trajectories = pstub->Trajectories(&tctx, {});
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::RobotState s;
    s.add_positions(-70 * kDeg);
    s.add_positions(40 * kDeg);
    v1::SetRobotStateResponse r;
    ASSERT_TRUE(pstub->SetRobotState(&ctx, s, &r).ok());
  }
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::SetGoalRequest req;
    req.mutable_joints()->add_values(70 * kDeg);
    req.mutable_joints()->add_values(-40 * kDeg);
    v1::SetGoalResponse r;
    ASSERT_TRUE(pstub->SetGoal(&ctx, req, &r).ok());
  }

  // Trajectories planned on C-space updates from sensor frames: each one's source time is a
  // frame the simulator published, later ones from later frames.
  constexpr int kWanted = 5;
  std::vector<v1::Trajectory> got;
  v1::Trajectory t;
  while (static_cast<int>(got.size()) < kWanted && trajectories->Read(&t)) {
    if (t.header().source_time_unix_ns() == 0) continue;  // planned on the initial C-space
    got.push_back(t);
  }
  ASSERT_EQ(static_cast<int>(got.size()), kWanted) << "perception:\n"
                                                   << perception.log() << "\ncspace:\n"
                                                   << cspace.log() << "\nplanning:\n"
                                                   << planning.log();
  tctx.TryCancel();
  int64_t previous = 0;
  for (const v1::Trajectory& tr : got) {
    const int64_t source = tr.header().source_time_unix_ns();
    EXPECT_TRUE(frames.Has(source)) << "trajectory " << tr.header().sequence() << ": source time "
                                    << source << " is no frame of the simulator's";
    EXPECT_GE(source, previous);
    previous = source;
    EXPECT_GT(tr.cspace_sequence(), 0U);
    EXPECT_NE(tr.status(), v1::PLAN_STATUS_UNSPECIFIED);
    std::printf("trajectory %llu: %s, %d waypoints, source -> published %.1f ms\n",
                static_cast<unsigned long long>(tr.header().sequence()),
                v1::PlanStatus_Name(tr.status()).c_str(), tr.waypoints_size(),
                static_cast<double>(tr.header().publish_time_unix_ns() - source) * 1e-6);
  }
  EXPECT_GT(got.back().header().source_time_unix_ns(), got.front().header().source_time_unix_ns());

  // Every stage took its input from the stream it follows.
  {
    auto stub = v1::PerceptionService::NewStub(testing::Channel(perception.address()));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::PerceptionStats s;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &s).ok());
    EXPECT_GT(s.accepted_frames(), 0U);
    EXPECT_GT(s.accepted_joint_states(), 0U);
    EXPECT_EQ(s.rejected(), 0U) << perception.log();
    EXPECT_GT(s.grid_updates(), 1U);
  }
  {
    auto stub = v1::CSpaceService::NewStub(testing::Channel(cspace.address()));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::CSpaceInfo info;
    ASSERT_TRUE(stub->GetInfo(&ctx, {}, &info).ok());
    EXPECT_GE(info.updates(), static_cast<uint64_t>(kWanted));
  }
  EXPECT_NE(perception.log().find("ilot-sim Sensors at " + sim.address() + ": connected"),
            std::string::npos)
      << perception.log();
  EXPECT_NE(cspace.log().find("perception GridUpdates at " + perception.address() + ": connected"),
            std::string::npos)
      << cspace.log();
  EXPECT_EQ(planning.Stop(SIGTERM), 0);
  EXPECT_EQ(cspace.Stop(SIGTERM), 0);
  EXPECT_EQ(perception.Stop(SIGTERM), 0);
}

}  // namespace
}  // namespace ilot
