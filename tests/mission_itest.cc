// The mission service driving the real planning, cspace and ilot-sim as processes on loopback.
// The test stands in for perception (empty grid deltas into cspace's Project at 4 Hz: every
// C-space update makes planning replan, on a workspace with nothing in it) and for the safety
// monitor (a SafetyMonitorService of its own: Risk samples with a protective stop the test
// switches, and the supervisor's job of forwarding planning's trajectories to the unsupervised
// simulator and its joint state to planning). Why not the real perception and safety monitor:
// on this cell's coarse 5 cm grid the 2-D SCARA's quill envelope (the quill's whole stroke, down
// to the table) meets the table's padded background cells in every configuration, so planning
// finds every start in collision (PLAN_STATUS_START_IN_COLLISION) whatever the mission asks.
//  - bad requests are refused naming the field and store nothing; roles are enforced;
//  - a one-task mission completes: the robot reaches the place station, cspace's part is on while
//    carrying and off after, cycle time reported, telemetry live;
//  - a protective stop holds the running mission automatically; it resumes when clear;
//  - kill -9 of the mission service mid-mission, restart on the same database: the mission goes
//    on with its current task from its start (the documented rule), tasks done are not run
//    again, and an MES-like watcher that reconnects with after_sequence sees every event once.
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
#include "ilot/rpc/server.h"
#include "ilot/util/subprocess.h"
#include "ilot/util/text_file.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
constexpr char kCoarseGrid[] = "-0.6,-0.7,-0.25,0.05,32,32,18";
constexpr char kPlanningRobot[] = "robots/abb-irb910sc-2d.yaml";
constexpr double kPi = 3.14159265358979323846;

struct Cell {
  std::string dir, scenario, lut, part_lut;
};

Cell MakeCell() {
  Cell c;
  c.dir = testing::FreshTempDir("mission_itest");
  auto text = util::ReadTextFile("scenarios/scara-table.yaml");
  EXPECT_TRUE(text.ok()) << text.status();
  std::string s = *text;
  const std::string robot = "../robots/";
  s.replace(s.find(robot), robot.size(), std::filesystem::absolute("robots").string() + "/");
  const std::size_t cycle = s.find("  cycle:");  // the robot moves for missions only
  s.erase(cycle, s.find('\n', cycle) + 1 - cycle);
  c.scenario = c.dir + "/cell.yaml";
  std::ofstream(c.scenario) << s;
  auto model = robot::RobotModel::Load(kPlanningRobot);
  auto part = robot::Part::Load("robots/tools/press-part.yaml");
  auto grid = grid::ParseGrid(kCoarseGrid);
  EXPECT_TRUE(model.ok() && part.ok() && grid.ok());
  lut::BuildOptions o;
  o.grid = *grid;
  c.lut = c.dir + "/scara-coarse.lut";
  EXPECT_TRUE(lut::BuildLut(*model, o, c.lut).ok());
  EXPECT_TRUE(model->Attach(*part).ok());
  o.bodies = {false, true};
  c.part_lut = c.dir + "/part-coarse.lut";
  EXPECT_TRUE(lut::BuildLut(*model, o, c.part_lut).ok());
  return c;
}

// The safety monitor's stand-in: Risk samples at 50 Hz (protective stop as the test sets it) and
// Decisions with the stop's reason; and the supervisor's forwarding: planning's trajectories to
// the controller (full joint vectors), the controller's joints to planning, the stop to the
// controller.
class FakeSafety final : public v1::SafetyMonitorService::Service {
 public:
  FakeSafety(const std::string& planning, const std::string& sim)
      : robot_(*robot::RobotModel::Load(kPlanningRobot)),
        planning_(v1::PlanningService::NewStub(testing::Channel(planning, "safety-monitor"))),
        sim_(v1::ControllerService::NewStub(testing::Channel(sim, "safety-monitor"))) {
    rpc::ServerOptions o;
    o.name = "fake-safety";
    o.credentials = testing::Credentials("safety-monitor");
    auto server = rpc::Server::Start(o, {this});
    EXPECT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    threads_.emplace_back([this] { Forward(); });
    threads_.emplace_back([this] { FeedState(); });
  }
  ~FakeSafety() override {
    stop_ = true;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (traj_ctx_) traj_ctx_->TryCancel();
    }
    server_->Shutdown(milliseconds(200));
    for (std::thread& t : threads_) t.join();
  }
  std::string address() const { return server_->address(); }
  std::string Summary() {
    std::lock_guard<std::mutex> lock(mu_);
    return "fake safety: " + std::to_string(forwarded_.load()) + " trajectories forwarded" +
           (refused_.empty() ? "" : "; first refused: " + refused_) + "; last: " + last_;
  }
  void SetStop(bool stop) {
    stop_engaged_ = stop;
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(2));
    v1::ProtectiveStopRequest req;
    req.set_engaged(stop);
    v1::ControllerState resp;
    EXPECT_TRUE(sim_->ProtectiveStop(&ctx, req, &resp).ok());
  }

  grpc::Status Risk(grpc::ServerContext* ctx, const v1::SubscribeRiskRequest*,
                    grpc::ServerWriter<v1::RiskSample>* w) override {
    for (uint64_t seq = 1; !stop_ && !ctx->IsCancelled(); ++seq) {
      v1::RiskSample s;
      s.mutable_header()->set_sequence(seq);
      s.set_protective_stop(stop_engaged_);
      s.set_speed_override(stop_engaged_ ? 0.0 : 1.0);
      v1::ControlPointRisk* p = s.add_points();
      p->set_name("effector");
      p->set_separation_m(stop_engaged_ ? 0.3 : 2.0);
      if (!w->Write(s)) break;
      std::this_thread::sleep_for(milliseconds(20));
    }
    return grpc::Status::OK;
  }
  grpc::Status Decisions(grpc::ServerContext* ctx, const v1::SubscribeDecisionsRequest*,
                         grpc::ServerWriter<v1::SafetyDecision>* w) override {
    bool last = !stop_engaged_;
    for (uint64_t seq = 1; !stop_ && !ctx->IsCancelled();) {
      if (stop_engaged_ != last) {
        last = stop_engaged_;
        v1::SafetyDecision d;
        d.mutable_header()->set_sequence(seq++);
        d.set_protective_stop(last);
        d.set_reason(last ? "zone:robot_cell" : "");
        if (!w->Write(d)) break;
      }
      std::this_thread::sleep_for(milliseconds(10));
    }
    return grpc::Status::OK;
  }

 private:
  void Forward() {
    while (!stop_) {
      auto ctx = std::make_unique<grpc::ClientContext>();
      {
        std::lock_guard<std::mutex> lock(mu_);
        traj_ctx_ = ctx.get();
      }
      auto reader = planning_->Trajectories(ctx.get(), {});
      v1::Trajectory t;
      while (!stop_ && reader->Read(&t)) {
        if (t.status() != v1::PLAN_STATUS_SUCCESS || t.waypoints_size() == 0) continue;
        // The first waypoint (t_s = 0) is the start planning planned from, which lags the robot
        // by the state's age: the controller would jump back to it with every new trajectory
        // and the robot would crawl. Left out, the controller approaches the next waypoint from
        // where the robot is.
        v1::JointTrajectory jt;
        for (const v1::TrajectoryWaypoint& w : t.waypoints()) {
          if (w.t_s() <= 0 && t.waypoints_size() > 1) continue;
          const std::vector<double> q =
              robot_.FullConfig(std::span<const double>(w.q().data(), w.q().size()));
          v1::TrajectoryWaypoint* out = jt.add_waypoints();
          out->mutable_q()->Assign(q.begin(), q.end());
          out->set_t_s(w.t_s());
        }
        grpc::ClientContext c;
        rpc::SetDeadline(c, milliseconds(500));
        v1::SetTrajectoryResponse r;
        const grpc::Status st = sim_->SetTrajectory(&c, jt, &r);
        if (st.ok()) {
          ++forwarded_;
          std::lock_guard<std::mutex> lock(mu_);
          last_ = "first " + jt.waypoints(0).ShortDebugString() + " last " +
                  jt.waypoints(jt.waypoints_size() - 1).ShortDebugString() + " n " +
                  std::to_string(jt.waypoints_size()) + " state after " +
                  r.state().ShortDebugString();
        } else {
          std::lock_guard<std::mutex> lock(mu_);
          if (refused_.empty()) refused_ = st.error_message() + "\n" + jt.DebugString();
        }
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        traj_ctx_ = nullptr;
      }
      (void)reader->Finish();
      std::this_thread::sleep_for(milliseconds(100));
    }
  }
  void FeedState() {
    for (uint64_t seq = 1; !stop_; ++seq) {
      grpc::ClientContext c;
      rpc::SetDeadline(c, milliseconds(500));
      v1::ControllerState cs;
      if (sim_->GetState(&c, {}, &cs).ok()) {
        v1::RobotState st;
        st.mutable_header()->set_sequence(seq);
        st.mutable_header()->set_source_time_unix_ns(cs.source_time_unix_ns());
        for (const robot::CSpaceAxis& a : robot_.axes()) {
          st.add_positions(cs.positions_rad_or_m(a.joint));
        }
        grpc::ClientContext pc;
        rpc::SetDeadline(pc, milliseconds(500));
        v1::SetRobotStateResponse r;
        (void)planning_->SetRobotState(&pc, st, &r);
      }
      std::this_thread::sleep_for(milliseconds(50));
    }
  }

  robot::RobotModel robot_;
  std::unique_ptr<v1::PlanningService::Stub> planning_;
  std::unique_ptr<v1::ControllerService::Stub> sim_;
  std::unique_ptr<rpc::Server> server_;
  std::atomic<bool> stop_{false}, stop_engaged_{false};
  std::atomic<int> forwarded_{0};
  std::mutex mu_;
  std::string refused_, last_;  // mu_
  grpc::ClientContext* traj_ctx_ = nullptr;
  std::vector<std::thread> threads_;
};

// Perception's stand-in: an empty grid delta into cspace's Project every 250 ms (each one a
// C-space update planning replans on).
class GridFeeder {
 public:
  explicit GridFeeder(const std::string& cspace)
      : stub_(v1::CSpaceService::NewStub(testing::Channel(cspace, "perception"))) {
    thread_ = std::thread([this] { Loop(); });
  }
  ~GridFeeder() {
    stop_ = true;
    thread_.join();
  }

 private:
  void Loop() {
    const grid::WorkspaceGrid g = *grid::ParseGrid(kCoarseGrid);
    while (!stop_) {
      grpc::ClientContext ctx;
      auto stream = stub_->Project(&ctx);
      std::thread drain([&] {
        v1::CSpaceUpdate u;
        while (stream->Read(&u)) {
        }
      });
      for (uint64_t seq = 1; !stop_; ++seq) {
        v1::GridDelta d;
        d.mutable_header()->set_sequence(seq);
        d.mutable_header()->set_source_time_unix_ns(
            std::chrono::duration_cast<std::chrono::nanoseconds>(
                std::chrono::system_clock::now().time_since_epoch())
                .count());
        v1::WorkspaceGrid* wg = d.mutable_grid();
        wg->mutable_origin_m()->set_x(g.origin_0.x());
        wg->mutable_origin_m()->set_y(g.origin_0.y());
        wg->mutable_origin_m()->set_z(g.origin_0.z());
        wg->set_cell_m(g.cell_m);
        wg->set_nx(static_cast<uint32_t>(g.dims[0]));
        wg->set_ny(static_cast<uint32_t>(g.dims[1]));
        wg->set_nz(static_cast<uint32_t>(g.dims[2]));
        if (!stream->Write(d)) break;
        std::this_thread::sleep_for(milliseconds(250));
      }
      stream->WritesDone();
      ctx.TryCancel();
      drain.join();
      (void)stream->Finish();
    }
  }
  std::unique_ptr<v1::CSpaceService::Stub> stub_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// sim (unsupervised), cspace and planning as processes; the test's grid feeder and safety
// stand-in; the mission service on them.
struct Loop {
  bool Start(const Cell& c) {
    testing::CellConfig config;
    config.scenario = c.scenario;
    config.lut = c.lut;
    config.planning_robot = kPlanningRobot;
    config.db = c.dir + "/cell.db";
    config.perception = false;
    config.safety_monitor = false;
    config.cspace_args = {"--part", "preform=" + c.part_lut};
    config.mission_args = {"--part",       "preform",    "--dwell-s",        "0.3",
                           "--tolerance",  "0.03",       "--move-timeout-s", "120",
                           "--perception", "127.0.0.1:1"};
    cell = std::make_unique<testing::CellProcesses>(config);
    if (!cell->StartServices()) return false;
    sim = cell->sim.get();
    cspace = cell->cspace.get();
    planning = cell->planning.get();
    feeder = std::make_unique<GridFeeder>(cspace->address());
    safety = std::make_unique<FakeSafety>(planning->address(), sim->address());
    const bool up = cell->StartMission(safety->address());
    mission = cell->mission.get();
    return up;
  }
  std::string Logs() {
    std::string out = cell ? cell->Logs() : "";
    if (safety) out += safety->Summary() + "\n";
    return out;
  }
  std::unique_ptr<testing::CellProcesses> cell;
  testing::ServiceProcess *sim = nullptr, *cspace = nullptr, *planning = nullptr,
                          *mission = nullptr;
  std::unique_ptr<GridFeeder> feeder;
  std::unique_ptr<FakeSafety> safety;
};

// An MES-like event follower: Watch from after_sequence = the last event it got, reconnecting
// whenever the stream ends (the service restarts).
class Watcher {
 public:
  explicit Watcher(std::string address) : address_(std::move(address)) {
    thread_ = std::thread([this] { Loop(); });
  }
  ~Watcher() {
    stop_ = true;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (ctx_) ctx_->TryCancel();
    }
    thread_.join();
  }
  std::vector<v1::MissionEvent> Events() {
    std::lock_guard<std::mutex> lock(mu_);
    return events_;
  }
  int connections() const { return connections_.load(); }

 private:
  void Loop() {
    auto stub = v1::MissionService::NewStub(testing::Channel(address_, "mes"));
    while (!stop_) {
      v1::WatchMissionsRequest req;
      {
        std::lock_guard<std::mutex> lock(mu_);
        req.set_after_sequence(events_.empty() ? 0 : events_.back().header().sequence());
        ctx_ = std::make_unique<grpc::ClientContext>();
      }
      auto reader = stub->Watch(ctx_.get(), req);
      v1::MissionEvent e;
      bool any = false;
      while (reader->Read(&e)) {
        if (!any) ++connections_;
        any = true;
        std::lock_guard<std::mutex> lock(mu_);
        events_.push_back(e);
      }
      (void)reader->Finish();
      if (!stop_) std::this_thread::sleep_for(milliseconds(100));
    }
  }
  const std::string address_;
  std::mutex mu_;
  std::unique_ptr<grpc::ClientContext> ctx_;
  std::vector<v1::MissionEvent> events_;
  std::atomic<bool> stop_{false};
  std::atomic<int> connections_{0};
  std::thread thread_;
};

v1::SubmitMissionRequest Stations(const std::vector<std::pair<std::string, std::string>>& tasks,
                                  const std::string& key) {
  v1::SubmitMissionRequest r;
  for (const auto& [a, b] : tasks) {
    v1::PickPlaceTask* t = r.add_tasks();
    t->mutable_pick()->set_station(a);
    t->mutable_place()->set_station(b);
  }
  r.set_idempotency_key(key);
  return r;
}

class Client {
 public:
  Client(const std::string& address, const std::string& identity)
      : stub_(v1::MissionService::NewStub(testing::Channel(address, identity))) {}
  grpc::Status Submit(const v1::SubmitMissionRequest& r, v1::SubmitMissionResponse* resp) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    return stub_->Submit(&ctx, r, resp);
  }
  v1::Mission Get(uint64_t id, bool must_exist = true) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::GetMissionRequest req;
    req.set_id(id);
    v1::Mission m;
    const grpc::Status st = stub_->Get(&ctx, req, &m);
    if (must_exist) {
      EXPECT_TRUE(st.ok()) << st.error_message();
    }
    return m;
  }
  int Count() {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::ListMissionsRequest req;
    req.set_page_size(500);
    v1::ListMissionsResponse resp;
    EXPECT_TRUE(stub_->List(&ctx, req, &resp).ok());
    return resp.missions_size();
  }
  // Polls until `pred(mission)` or `timeout`.
  template <class Pred>
  bool WaitFor(uint64_t id, Pred pred, seconds timeout, v1::Mission* last) {
    const auto start = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - start < timeout) {
      *last = Get(id, false);
      if (last->id() == id && pred(*last)) return true;
      std::this_thread::sleep_for(milliseconds(50));
    }
    return false;
  }
  v1::MissionService::Stub& stub() { return *stub_; }

 private:
  std::unique_ptr<v1::MissionService::Stub> stub_;
};

std::vector<std::string> EnabledParts(const std::string& cspace) {
  auto stub = v1::CSpaceService::NewStub(testing::Channel(cspace));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(5));
  v1::CSpaceInfo info;
  EXPECT_TRUE(stub->GetInfo(&ctx, {}, &info).ok());
  return {info.enabled_parts().begin(), info.enabled_parts().end()};
}

TEST(MissionLoop, CompletesSurvivesKill9AndWatchHasNoGap) {
  const Cell cell = MakeCell();
  Loop loop;
  ASSERT_TRUE(loop.Start(cell)) << loop.Logs();
  Client mes(loop.mission->address(), "mes");
  Watcher watcher(loop.mission->address());

  // Bad requests: INVALID_ARGUMENT naming the field, nothing stored. Roles: a service may read,
  // not submit.
  v1::SubmitMissionResponse resp;
  grpc::Status st = mes.Submit(Stations({{"pick", "oven"}}, ""), &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message().rfind("tasks[0].place.station:", 0), 0u) << st.error_message();
  st = mes.Submit(v1::SubmitMissionRequest{}, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message().rfind("tasks:", 0), 0u) << st.error_message();
  v1::SubmitMissionRequest far = Stations({{"pick", "place"}}, "");
  far.mutable_tasks(0)->mutable_pick()->mutable_joints()->add_values(0);  // 1 value of 4
  st = mes.Submit(far, &resp);
  EXPECT_EQ(st.error_message().rfind("tasks[0].pick", 0), 0u) << st.error_message();
  v1::SubmitMissionRequest late = Stations({{"pick", "place"}}, "");
  late.set_deadline_unix_ns(1'000'000'000);
  st = mes.Submit(late, &resp);
  EXPECT_EQ(st.error_message().rfind("deadline_unix_ns:", 0), 0u) << st.error_message();
  EXPECT_EQ(mes.Count(), 0);
  Client service(loop.mission->address(), "planning");
  st = service.Submit(Stations({{"pick", "place"}}, ""), &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(service.Count(), 0) << "but may list";

  // 1. A one-task mission completes.
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(mes.Submit(Stations({{"pick", "place"}}, "mes-order-1"), &resp).ok());
  EXPECT_TRUE(resp.created());
  const uint64_t first = resp.mission().id();
  v1::SubmitMissionResponse again;
  ASSERT_TRUE(mes.Submit(Stations({{"pick", "place"}}, "mes-order-1"), &again).ok());
  EXPECT_FALSE(again.created());
  EXPECT_EQ(again.mission().id(), first);
  bool part_on_while_carrying = false;
  {
    auto tel_stub = v1::MissionService::NewStub(testing::Channel(loop.mission->address(), "mes"));
    grpc::ClientContext ctx;
    auto tel = tel_stub->Telemetry(&ctx, {});
    v1::CellTelemetry t;
    int samples = 0;
    bool safety = false, to_place = false;
    while (tel->Read(&t) && std::chrono::steady_clock::now() - t0 < seconds(60)) {
      ++samples;
      EXPECT_EQ(t.joint_positions_size(), 4);
      safety |= t.safety_connected();
      if (t.phase() == "to_place" && !to_place) {
        to_place = true;
        const std::vector<std::string> parts = EnabledParts(loop.cspace->address());
        part_on_while_carrying = parts == std::vector<std::string>{"preform"};
      }
      if (t.mission_id() == 0 && to_place) break;  // done
    }
    ctx.TryCancel();
    EXPECT_GT(samples, 5);
    EXPECT_TRUE(safety);
    EXPECT_TRUE(to_place) << loop.Logs();
  }
  v1::Mission m;
  ASSERT_TRUE(mes.WaitFor(
      first, [](const v1::Mission& x) { return x.state() >= v1::MISSION_STATE_COMPLETED; },
      seconds(150), &m))
      << m.DebugString() << loop.Logs();
  ASSERT_EQ(m.state(), v1::MISSION_STATE_COMPLETED) << m.DebugString() << loop.Logs();
  EXPECT_TRUE(part_on_while_carrying);
  EXPECT_TRUE(EnabledParts(loop.cspace->address()).empty()) << "released at the place";
  const double cycle = m.tasks(0).cycle_time_s();
  EXPECT_GT(cycle, 0.6);  // two dwells of 0.3 s and two moves
  EXPECT_LT(cycle, 120.0);
  std::printf("task cycle time pick -> place: %.2f s\n", cycle);
  {
    auto ctl = v1::ControllerService::NewStub(testing::Channel(loop.sim->address()));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::ControllerState cs;
    ASSERT_TRUE(ctl->GetState(&ctx, {}, &cs).ok());
    EXPECT_NEAR(cs.positions_rad_or_m(0), 70 * kPi / 180, 0.05) << "at the place station";
    EXPECT_NEAR(cs.positions_rad_or_m(1), -40 * kPi / 180, 0.05);
  }

  // 2. A two-task mission; kill -9 the service while task 1 runs, restart on the same file.
  ASSERT_TRUE(mes.Submit(Stations({{"place", "pick"}, {"pick", "place"}}, "order-2"), &resp).ok());
  const uint64_t second = resp.mission().id();
  // A protective stop (a person in the robot-only zone) holds it automatically; clear, it resumes.
  ASSERT_TRUE(mes.WaitFor(
      second, [](const v1::Mission& x) { return x.state() == v1::MISSION_STATE_RUNNING; },
      seconds(30), &m))
      << m.DebugString();
  loop.safety->SetStop(true);
  ASSERT_TRUE(mes.WaitFor(
      second, [](const v1::Mission& x) { return x.state() == v1::MISSION_STATE_HELD; }, seconds(10),
      &m))
      << m.DebugString();
  EXPECT_FALSE(m.held_by_operator());
  EXPECT_EQ(m.reason(), "protective stop: zone:robot_cell");
  std::this_thread::sleep_for(seconds(1));
  EXPECT_EQ(mes.Get(second).state(), v1::MISSION_STATE_HELD) << "held while the stop lasts";
  loop.safety->SetStop(false);
  ASSERT_TRUE(mes.WaitFor(
      second, [](const v1::Mission& x) { return x.state() == v1::MISSION_STATE_RUNNING; },
      seconds(10), &m))
      << m.DebugString();
  ASSERT_TRUE(mes.WaitFor(
      second,
      [](const v1::Mission& x) {
        return x.current_task() == 1 && x.tasks(1).attempts() == 1 &&
               x.state() == v1::MISSION_STATE_RUNNING;
      },
      seconds(90), &m))
      << m.DebugString() << loop.Logs();
  std::this_thread::sleep_for(milliseconds(300));  // in the middle of its move to the pick
  loop.mission->Stop(SIGKILL);
  ASSERT_TRUE(loop.mission->Restart()) << loop.Logs();
  Client mes2(loop.mission->address(), "mes");
  ASSERT_TRUE(mes2.WaitFor(
      second, [](const v1::Mission& x) { return x.state() >= v1::MISSION_STATE_COMPLETED; },
      seconds(120), &m))
      << m.DebugString() << loop.Logs();
  EXPECT_EQ(m.state(), v1::MISSION_STATE_COMPLETED) << m.DebugString() << loop.Logs();
  EXPECT_EQ(m.tasks(0).attempts(), 1u) << "a task done is never run again";
  EXPECT_EQ(m.tasks(1).attempts(), 2u) << "the task in progress ran again from its start";
  EXPECT_EQ(mes2.Get(first).state(), v1::MISSION_STATE_COMPLETED) << "nothing lost";

  // 3. The watcher reconnected with after_sequence: every event exactly once, in order, the same
  // as a fresh replay from 0.
  std::this_thread::sleep_for(milliseconds(500));
  const std::vector<v1::MissionEvent> seen = watcher.Events();
  EXPECT_GE(watcher.connections(), 2);
  std::vector<v1::MissionEvent> replay;
  {
    auto stub = v1::MissionService::NewStub(testing::Channel(loop.mission->address(), "ops"));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(3));
    auto reader = stub->Watch(&ctx, {});
    v1::MissionEvent e;
    while (reader->Read(&e)) {
      replay.push_back(e);
      if (replay.size() == seen.size()) break;
    }
    ctx.TryCancel();
  }
  ASSERT_EQ(seen.size(), replay.size());
  int recovered = 0, done_task0 = 0;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].header().sequence(), i + 1) << "no gap, no duplicate";
    EXPECT_EQ(seen[i].header().sequence(), replay[i].header().sequence());
    EXPECT_EQ(seen[i].type(), replay[i].type());
    if (seen[i].mission_id() == second) {
      recovered += seen[i].type() == v1::MISSION_EVENT_TYPE_RECOVERED;
      done_task0 += seen[i].type() == v1::MISSION_EVENT_TYPE_TASK_DONE && seen[i].task() == 0;
    }
  }
  EXPECT_EQ(recovered, 1);
  EXPECT_EQ(done_task0, 1);
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().type(), v1::MISSION_EVENT_TYPE_COMPLETED);
  // after_sequence beyond the newest event: refused.
  {
    auto stub = v1::MissionService::NewStub(testing::Channel(loop.mission->address(), "mes"));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(3));
    v1::WatchMissionsRequest req;
    req.set_after_sequence(seen.back().header().sequence() + 1000);
    auto reader = stub->Watch(&ctx, req);
    v1::MissionEvent e;
    EXPECT_FALSE(reader->Read(&e));
    EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::OUT_OF_RANGE);
  }
  std::printf("events %zu, watcher connections %d\n", seen.size(), watcher.connections());

  // 4. The MES example program: submits, follows its mission's events through a restart of the
  // service (SIGTERM, same database), prints telemetry, exits 0 once the mission completed.
  {
    const std::string out = cell.dir + "/mes-example.out";
    util::SpawnOptions o;
    o.out = util::Stream::kFile;
    o.out_path = out;
    o.err = util::Stream::kFile;
    o.err_path = cell.dir + "/mes-example.err";
    auto example = util::Subprocess::Spawn(
        {ILOT_BIN_DIR "/ilot-mes-example", "--server", loop.mission->address(), "--tls-dir",
         testing::TlsDir(), "--cycles", "1", "--key", "example-1"},
        o);
    ASSERT_TRUE(example.ok()) << example.status();
    const uint64_t third = second + 1;
    Client ops(loop.mission->address(), "ops");
    ASSERT_TRUE(ops.WaitFor(
        third, [](const v1::Mission& x) { return x.state() == v1::MISSION_STATE_RUNNING; },
        seconds(30), &m));
    const auto restart = std::chrono::steady_clock::now();
    ASSERT_TRUE(loop.mission->Restart()) << loop.Logs();
    std::printf("mission service restarted (SIGTERM, same database) in %.2f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - restart).count());
    const util::ExitStatus exit = example->Wait();
    const std::string text = util::ReadTextFile(out).value_or("");
    EXPECT_TRUE(exit.exited() && exit.exit_code() == 0)
        << exit.ToString() << "\n"
        << text << util::ReadTextFile(o.err_path).value_or("");
    EXPECT_NE(text.find("mission " + std::to_string(third) + " MISSION_STATE_COMPLETED"),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("telemetry: mission"), std::string::npos) << text;
    EXPECT_EQ(text.find("event stream reopened 0 times"), std::string::npos) << text;
    std::printf("ilot-mes-example:\n%s", text.c_str());
  }
  EXPECT_EQ(loop.mission->Stop(SIGTERM), 0) << loop.mission->log();
}

}  // namespace
}  // namespace ilot
