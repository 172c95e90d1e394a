// The closed loop across the real services as processes on loopback, with the safety monitor the
// only commander of the (supervised) simulator: ilot-sim -> perception --sim -> cspace
// --perception -> planning; safety-monitor follows perception, cspace and planning, reads the
// controller's joint state and gates the robot. The robot runs the scenario's pick-and-place
// cycle (planning has no goal: the monitor limits motion it was not shown a plan for by its
// measured speed). scara-table with a coarse grid (5 cm) so the LUT builds in seconds, and its
// operator scripted to walk up to the table, reach in over it, and leave.
//  - a person walks up: the override falls, the robot stops before any contact (ground truth),
//    and moves again once they leave;
//  - a sensor stream stops: protective stop with reason stale:sensor:<name>;
//  - kill -9 of the safety monitor: the simulator stops the robot by itself within its deadline.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/lut_file.h"
#include "ilot/robot/robot_model.h"
#include "ilot/rpc/client.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"
#include "ilot/v1/sim.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
constexpr char kCoarseGrid[] = "-0.6,-0.7,-0.25,0.05,32,32,18";
constexpr char kPlanningRobot[] = "robots/abb-irb910sc-2d.yaml";

struct Cell {
  std::string dir, scenario, lut;
};

// scara-table with a LiDAR added and its operator re-scripted: waits away from the table for
// 9 s, walks up to it, reaches over it for 5 s, walks back and stays away.
Cell MakeCell() {
  Cell c;
  c.dir = testing::FreshTempDir("safety_itest");
  const std::string s = testing::ScaraTableWithLidar(
      "people:\n"
      "  - name: operator\n"
      "    colour: [60, 90, 200]\n"
      "    script:\n"
      "      - {type: reach, position: [1.6, 1.4], heading_deg: -90, period_s: 3.0, reach_s: 0.1,\n"
      "         reach_max: 0.2, duration_s: 9}\n"
      "      - {type: walk, waypoints: [[1.6, 1.4], [0.35, 0.62]], speed: 1.0,\n"
      "         final_heading_deg: -90}\n"
      "      - {type: reach, position: [0.35, 0.62], heading_deg: -90, period_s: 2.0, reach_s: "
      "1.5,\n"
      "         reach_max: 0.55, both_arms: true, duration_s: 5}\n"
      "      - {type: walk, waypoints: [[0.35, 0.62], [1.6, 1.4]], speed: 1.0}\n");
  c.scenario = c.dir + "/cell.yaml";
  std::ofstream(c.scenario) << s;
  auto model = robot::RobotModel::Load(kPlanningRobot);
  auto grid = grid::ParseGrid(kCoarseGrid);
  EXPECT_TRUE(model.ok() && grid.ok());
  lut::BuildOptions o;
  o.grid = *grid;
  c.lut = c.dir + "/scara-coarse.lut";
  EXPECT_TRUE(lut::BuildLut(*model, o, c.lut).ok());
  return c;
}

// The whole cell but the mission service: every service as a process, the simulator
// supervised (its default deadline).
struct Loop {
  bool Start(const Cell& c) {
    testing::CellConfig config;
    config.scenario = c.scenario;
    config.lut = c.lut;
    config.planning_robot = kPlanningRobot;
    config.grid = kCoarseGrid;
    config.mission = false;
    cell = std::make_unique<testing::CellProcesses>(config);
    const bool up = cell->StartServices();
    sim = cell->sim.get();
    monitor = cell->monitor.get();
    return up;
  }
  std::string Logs() { return cell ? cell->Logs() : ""; }
  v1::TruthSnapshot Truth() {
    auto stub = v1::SimService::NewStub(testing::Channel(sim->address()));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::TruthSnapshot t;
    EXPECT_TRUE(stub->GetTruth(&ctx, {}, &t).ok());
    return t;
  }
  v1::SafetyState State() {
    auto stub = v1::SafetyMonitorService::NewStub(testing::Channel(monitor->address(), "mes"));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::SafetyState s;
    EXPECT_TRUE(stub->GetState(&ctx, {}, &s).ok());
    return s;
  }

  std::unique_ptr<testing::CellProcesses> cell;
  testing::ServiceProcess* sim = nullptr;
  testing::ServiceProcess* monitor = nullptr;
};

bool Moving(const v1::ControllerState& c) {
  for (double v : c.velocities()) {
    if (std::abs(v) > 1e-6) return true;
  }
  return false;
}

// Decisions read from the monitor's stream on a thread, as the MES would.
class DecisionLog {
 public:
  explicit DecisionLog(const std::string& address)
      : stub_(v1::SafetyMonitorService::NewStub(testing::Channel(address, "mes"))),
        reader_(stub_->Decisions(&ctx_, {})),
        thread_([this] {
          v1::SafetyDecision d;
          while (reader_->Read(&d)) {
            std::lock_guard<std::mutex> lock(mu_);
            all_.push_back(d);
          }
        }) {}
  ~DecisionLog() {
    ctx_.TryCancel();
    thread_.join();
  }
  std::vector<v1::SafetyDecision> All() {
    std::lock_guard<std::mutex> lock(mu_);
    return all_;
  }

 private:
  std::mutex mu_;
  std::vector<v1::SafetyDecision> all_;
  std::unique_ptr<v1::SafetyMonitorService::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<v1::SafetyDecision>> reader_;
  std::thread thread_;
};

TEST(SafetyLoop, PersonApproachSensorSilenceAndAKilledMonitor) {
  const Cell cell = MakeCell();
  Loop loop;
  ASSERT_TRUE(loop.Start(cell)) << loop.Logs();
  DecisionLog decisions(loop.monitor->address());

  // 1. The operator walks up (from t = 9 s: the robot first moves with nobody near, even on a
  // loaded machine where the cell takes seconds to settle), reaches in (about 10.5-15.5 s), leaves.
  bool moved_far = false, slowed = false, stopped_near = false, moved_after = false;
  bool came_near = false;
  double min_distance_moving = 1e9;
  int contacts_moving = 0;
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < seconds(27)) {
    const v1::TruthSnapshot t = loop.Truth();
    const bool moving = Moving(t.controller());
    const double distance = t.min_human_robot_distance_m();
    if (moving) {
      min_distance_moving = std::min(min_distance_moving, distance);
      contacts_moving += t.contact() ? 1 : 0;
    }
    const double override_factor = t.controller().speed_override();
    const bool held = t.controller().protective_stop() || override_factor == 0;
    came_near |= distance < 0.8;
    moved_far |= !came_near && moving && distance > 1.2;
    slowed |= override_factor > 0 && override_factor < 0.9;
    stopped_near |= held && distance < 0.8;
    moved_after |= stopped_near && moving && distance > 1.0;
    std::this_thread::sleep_for(milliseconds(20));
  }
  EXPECT_TRUE(moved_far) << loop.Logs();
  EXPECT_TRUE(slowed);
  EXPECT_TRUE(stopped_near);
  EXPECT_TRUE(moved_after) << "the robot did not resume after the person left";
  EXPECT_EQ(contacts_moving, 0);
  std::printf("min true human-robot distance while moving: %.3f m\n", min_distance_moving);
  const std::vector<v1::SafetyDecision> log = decisions.All();
  ASSERT_FALSE(log.empty());
  bool separation_or_ssm = false;
  for (const v1::SafetyDecision& d : log) {
    separation_or_ssm |= d.reason() == "ssm" || d.reason().rfind("separation:", 0) == 0;
  }
  EXPECT_TRUE(separation_or_ssm);
  for (std::size_t i = 1; i < log.size(); ++i) {
    EXPECT_GT(log[i].header().sequence(), log[i - 1].header().sequence());
  }

  // 2. The ToF camera goes silent for 1 s: protective stop naming it.
  {
    auto stub = v1::SimService::NewStub(testing::Channel(loop.sim->address()));  // ops
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::InjectFaultRequest req;
    req.set_sensor("tof_top");
    req.set_silent_for_s(1.0);
    v1::InjectFaultResponse resp;
    ASSERT_TRUE(stub->InjectFault(&ctx, req, &resp).ok());
  }
  bool stale_stop = false;
  for (int i = 0; i < 100 && !stale_stop; ++i) {
    const v1::SafetyState s = loop.State();
    stale_stop = s.last().protective_stop() && s.last().reason() == "stale:sensor:tof_top";
    std::this_thread::sleep_for(milliseconds(10));
  }
  EXPECT_TRUE(stale_stop) << loop.State().DebugString();
  EXPECT_TRUE(loop.Truth().controller().protective_stop());
  // Fresh data again: it releases by itself (no operator reset configured).
  bool released = false;
  for (int i = 0; i < 300 && !released; ++i) {
    released = !loop.State().last().protective_stop();
    std::this_thread::sleep_for(milliseconds(10));
  }
  EXPECT_TRUE(released) << loop.State().DebugString();

  // 3. kill -9 the safety monitor: the simulator holds the robot by itself within its deadline.
  bool moving_now = false;
  for (int i = 0; i < 300 && !moving_now; ++i) {
    moving_now = Moving(loop.Truth().controller());
    std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_TRUE(moving_now) << "the robot should move again before the kill";
  const auto killed = std::chrono::steady_clock::now();
  loop.monitor->Stop(SIGKILL);
  bool held = false;
  while (!held && std::chrono::steady_clock::now() - killed < seconds(2)) {
    const v1::ControllerState c = loop.Truth().controller();
    held = c.supervisor_timeout() && !Moving(c);
    if (!held) std::this_thread::sleep_for(milliseconds(5));
  }
  const double held_after_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - killed).count();
  EXPECT_TRUE(held);
  // The deadline (100 ms) plus one simulation step and the polling; generous for a loaded CI.
  EXPECT_LT(held_after_ms, 400.0);
  std::printf("robot held %.0f ms after kill -9 of the safety monitor\n", held_after_ms);
}

}  // namespace
}  // namespace ilot
