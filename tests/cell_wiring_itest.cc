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

// Source times of the depth frames and scans the simulator published (RGB fuses into nothing),
// read by an observer subscribed to its Sensors stream beside perception (the simulator fans out
// to every subscriber, so it sees what perception sees) until the stream ends.
class FrameLog {
 public:
  explicit FrameLog(const std::string& sim_address)
      : stub_(v1::SimService::NewStub(testing::Channel(sim_address))),
        reader_(stub_->Sensors(&ctx_, {})),
        thread_([this] {
          v1::SensorInput in;
          while (reader_->Read(&in)) {
            if (!in.has_frame() || in.frame().has_rgb()) continue;
            std::lock_guard<std::mutex> lock(mu);
            source_times.insert(in.frame().header().source_time_unix_ns());
          }
        }) {}
  ~FrameLog() {
    ctx_.TryCancel();
    thread_.join();
  }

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
  /// The source time of the first frame observed (waits for it; 0 if none comes).
  int64_t First() {
    for (int i = 0; i < 500; ++i) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (!source_times.empty()) return *source_times.begin();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return 0;
  }
  std::string Near(int64_t t) {
    std::lock_guard<std::mutex> lock(mu);
    auto it = source_times.lower_bound(t);
    std::string out;
    if (it != source_times.begin()) out += std::to_string(*std::prev(it)) + " ";
    if (it != source_times.end()) out += std::to_string(*it);
    return out + " (" + std::to_string(source_times.size()) + " frames)";
  }

  std::mutex mu;
  std::set<int64_t> source_times;

 private:
  std::unique_ptr<v1::SimService::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<v1::SensorInput>> reader_;
  std::thread thread_;
};

// The next `n` trajectories planned on C-space updates from sensor frames (source time after
// `after_ns`); fewer if the stream ends.
std::vector<v1::Trajectory> NextFromFrames(grpc::ClientReader<v1::Trajectory>& reader, int n,
                                           int64_t after_ns) {
  std::vector<v1::Trajectory> got;
  v1::Trajectory t;
  while (static_cast<int>(got.size()) < n && reader.Read(&t)) {
    if (t.header().source_time_unix_ns() > after_ns) got.push_back(t);
  }
  return got;
}

// Each trajectory's source time is a frame of `frames`, in order, later ones from later frames.
void ExpectFromFrames(const std::vector<v1::Trajectory>& got, FrameLog& frames,
                      const std::string& metrics) {
  int64_t previous = 0;
  for (const v1::Trajectory& tr : got) {
    const int64_t source = tr.header().source_time_unix_ns();
    EXPECT_TRUE(frames.Has(source))
        << "trajectory " << tr.header().sequence() << ": source time " << source
        << " is no frame of the simulator's; nearest: " << frames.Near(source) << "\n"
        << metrics;
    EXPECT_GE(source, previous);
    previous = source;
    EXPECT_GT(tr.cspace_sequence(), 0U);
    EXPECT_NE(tr.status(), v1::PLAN_STATUS_UNSPECIFIED);
    std::printf("trajectory %llu: %s, %d waypoints, source -> published %.1f ms\n",
                static_cast<unsigned long long>(tr.header().sequence()),
                v1::PlanStatus_Name(tr.status()).c_str(), tr.waypoints_size(),
                static_cast<double>(tr.header().publish_time_unix_ns() - source) * 1e-6);
  }
  ASSERT_FALSE(got.empty());
  EXPECT_GT(got.back().header().source_time_unix_ns(), got.front().header().source_time_unix_ns());
}

TEST(CellWiring, TrajectoriesComeFromSimulatorFramesWithNoForwarder) {
  const std::string lut_path = BuildCoarseScaraLut();
  ASSERT_FALSE(lut_path.empty());
  testing::ServiceProcess sim(ILOT_BIN_DIR "/ilot-sim",
                              {"--scenario", kScenario, "--supervisor-deadline-ms", "0"});
  ASSERT_TRUE(sim.Start()) << sim.log();

  auto frames = std::make_unique<FrameLog>(sim.address());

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

  // Trajectories planned on C-space updates from sensor frames (not on the initial C-space).
  constexpr int kWanted = 5;
  const std::vector<v1::Trajectory> got = NextFromFrames(*trajectories, kWanted, 0);
  ASSERT_EQ(static_cast<int>(got.size()), kWanted) << "perception:\n"
                                                   << perception.log() << "\ncspace:\n"
                                                   << cspace.log() << "\nplanning:\n"
                                                   << planning.log();
  ExpectFromFrames(got, *frames, testing::HttpGet(sim.metrics_port(), "/metrics"));

  // The simulator restarts on its address: perception reconnects by itself, and trajectories
  // come from the new simulator's frames (those the new observer saw: it subscribes after
  // perception may have).
  frames.reset();
  const int64_t before_restart = got.back().header().source_time_unix_ns();
  ASSERT_TRUE(sim.Restart()) << sim.log();
  frames = std::make_unique<FrameLog>(sim.address());
  const int64_t first_observed = frames->First();
  ASSERT_GT(first_observed, before_restart);
  const std::vector<v1::Trajectory> after = NextFromFrames(*trajectories, 3, first_observed - 1);
  ASSERT_EQ(after.size(), 3U) << perception.log();
  ExpectFromFrames(after, *frames, testing::HttpGet(sim.metrics_port(), "/metrics"));
  tctx.TryCancel();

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
    EXPECT_GE(info.updates(), static_cast<uint64_t>(kWanted + 3));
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
