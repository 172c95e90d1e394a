// Faults on the whole cell (tests/service_process.h CellProcesses: ilot-sim supervised,
// perception, cspace, planning, safety-monitor and mission as processes, mutual TLS): every
// service is killed with SIGKILL in turn while missions are accepted and one is running, then
// restarted on its ports by the test.
//  - the robot is stopped within the watchdog deadline where the cell's rules say it must be
//    (simulator ground truth): the safety monitor killed -> the simulator holds it by itself
//    (supervisor deadline, 100 ms); perception killed -> the monitor's input watchdog stops it;
//  - the killed service serves again and the stops are released once the cell is whole;
//  - nothing lost: every accepted mission is still there, its state one the restart rule of
//    services/mission/README.md allows (RUNNING goes on after a RECOVERED event), the event
//    sequence of the cell is 1..N without gap or duplicate and an MES watcher that reconnected
//    through every restart saw exactly that sequence;
//  - the mission database passes `PRAGMA integrity_check`; lut-job (which built the cell's LUT),
//    killed in the middle of another build, leaves its cache intact: every LUT passes its
//    checksums under its own hash, and the cell's LUT is still a cache hit.
// The robot first runs the scenario's own cycle under the monitor; once a mission runs, planning
// (which on this coarse 5 cm grid finds the SCARA's start in collision, see mission_itest.cc)
// holds it at its start, so missions wait in RUNNING with a long move timeout: what is checked
// for them is persistence, and for the robot that the stop a kill must cause is raised (it was
// not before) with the robot not moving, within the deadline.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/lut_file.h"
#include "ilot/mes/mes_client.h"
#include "ilot/robot/robot_model.h"
#include "ilot/rpc/client.h"
#include "ilot/util/subprocess.h"
#include "ilot/util/text_file.h"
#include "ilot/v1/lut.grpc.pb.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"
#include "ilot/v1/sim.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
using Clock = std::chrono::steady_clock;
constexpr char kCoarseGrid[] = "-0.6,-0.7,-0.25,0.05,32,32,18";
constexpr char kPlanningRobot[] = "robots/abb-irb910sc-2d.yaml";

struct Files {
  std::string dir, scenario, lut;
};

// scara-table with its operator standing away from the table for good (the robot runs its
// cycle at full speed unless a fault stops it).
Files MakeFiles() {
  Files f;
  f.dir = testing::FreshTempDir("fault_itest");
  const std::string s = testing::ScaraTableWithLidar(
      "people:\n"
      "  - name: operator\n"
      "    colour: [60, 90, 200]\n"
      "    script:\n"
      "      - {type: reach, position: [1.6, 1.4], heading_deg: -90, period_s: 3.0, reach_s: 0.1,\n"
      "         reach_max: 0.2}\n");
  f.scenario = f.dir + "/cell.yaml";
  std::ofstream(f.scenario) << s;
  return f;
}

// lut-job builds (or finds in its cache) the SCARA LUT on `cell_m` cells over the coarse grid's
// box; the job's end.
v1::SubmitBuildRequest ScaraBuild(double cell_m) {
  v1::SubmitBuildRequest req;
  auto robot = util::ReadTextFile(kPlanningRobot);
  EXPECT_TRUE(robot.ok());
  req.set_robot_yaml(*robot);
  auto* g = req.mutable_grid();
  g->mutable_origin_m()->set_x(-0.6);
  g->mutable_origin_m()->set_y(-0.7);
  g->mutable_origin_m()->set_z(-0.25);
  g->set_cell_m(cell_m);
  g->set_nx(static_cast<uint32_t>(std::lround(1.6 / cell_m)));
  g->set_ny(static_cast<uint32_t>(std::lround(1.6 / cell_m)));
  g->set_nz(static_cast<uint32_t>(std::lround(0.9 / cell_m)));
  return req;
}

v1::SubmitBuildResponse SubmitBuild(const std::string& address, const v1::SubmitBuildRequest& r) {
  auto stub = v1::LutJobService::NewStub(testing::Channel(address, "ops"));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(30));
  v1::SubmitBuildResponse resp;
  const grpc::Status st = stub->SubmitBuild(&ctx, r, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return resp;
}

v1::JobProgress WaitJob(const std::string& address, const std::string& job) {
  auto stub = v1::LutJobService::NewStub(testing::Channel(address, "ops"));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::minutes(3));
  v1::WatchJobRequest w;
  w.set_job_id(job);
  auto reader = stub->WatchJob(&ctx, w);
  v1::JobProgress p, last;
  while (reader->Read(&p)) last = p;
  reader->Finish();
  return last;
}

// Every LUT in lut-job's cache passes its checksums (header, body, its name's hash); no
// temporary is left under a LUT's name.
void ExpectCacheIntact(const std::string& cache) {
  int luts = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(cache)) {
    if (!e.is_regular_file() || e.path().extension() != ".lut") continue;
    if (e.path().string().find("/jobs/") != std::string::npos) continue;  // a job's shards
    ++luts;
    auto l = lut::LutFile::Open(e.path().string());
    EXPECT_TRUE(l.ok()) << e.path() << ": " << l.status();
    if (l.ok()) {
      EXPECT_NE(e.path().filename().string().find(l->content_hash_hex()), std::string::npos)
          << e.path() << " holds " << l->content_hash_hex();
    }
  }
  EXPECT_GE(luts, 1);
}

bool Moving(const v1::ControllerState& c) {
  for (double v : c.velocities()) {
    if (std::abs(v) > 1e-6) return true;
  }
  return false;
}

v1::TruthSnapshot Truth(const std::string& sim, bool* ok = nullptr) {
  auto stub = v1::SimService::NewStub(testing::Channel(sim));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, milliseconds(500));
  v1::TruthSnapshot t;
  const bool good = stub->GetTruth(&ctx, {}, &t).ok();
  if (ok) *ok = good;
  return t;
}

// True once `pred(truth)` holds, polling the simulator until `timeout`; the time it took.
bool WaitTruth(const std::string& sim, Clock::duration timeout,
               const std::function<bool(const v1::TruthSnapshot&)>& pred, double* ms = nullptr) {
  const auto start = Clock::now();
  while (Clock::now() - start < timeout) {
    bool ok = false;
    const v1::TruthSnapshot t = Truth(sim, &ok);
    if (ok && pred(t)) {
      if (ms) *ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
      return true;
    }
    std::this_thread::sleep_for(milliseconds(5));
  }
  return false;
}

// An MES following every event of the cell through restarts (clients/mes).
class Watcher {
 public:
  explicit Watcher(const std::string& address)
      : client_(testing::Channel(address, "mes"),
                [] {
                  mes::ClientOptions o;
                  o.retry_backoff = milliseconds(100);
                  return o;
                }()),
        thread_([this] {
          result_ = client_.FollowEvents(
              0, 0,
              [this](const v1::MissionEvent& e) {
                std::lock_guard<std::mutex> lock(mu_);
                seen_.push_back(e.header().sequence());
                return true;
              },
              &stop_);
        }) {}
  ~Watcher() { Stop(); }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  std::vector<uint64_t> seen() {
    std::lock_guard<std::mutex> lock(mu_);
    return seen_;
  }
  int reconnects() const { return client_.event_reconnects(); }

 private:
  mes::MesClient client_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::vector<uint64_t> seen_;
  absl::StatusOr<uint64_t> result_ = uint64_t{0};
  std::thread thread_;
};

std::vector<v1::Mission> List(const std::string& address) {
  auto stub = v1::MissionService::NewStub(testing::Channel(address, "ops"));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(2));
  v1::ListMissionsResponse resp;
  if (!stub->List(&ctx, {}, &resp).ok()) return {};
  return {resp.missions().begin(), resp.missions().end()};
}

std::string MonitorState(const std::string& address) {
  auto stub = v1::SafetyMonitorService::NewStub(testing::Channel(address, "mes"));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(2));
  v1::SafetyState s;
  return stub->GetState(&ctx, {}, &s).ok() ? s.DebugString() : "(no monitor state)";
}

std::vector<v1::MissionEvent> AllEvents(const std::string& address) {
  auto stub = v1::MissionService::NewStub(testing::Channel(address, "ops"));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, milliseconds(1500));  // Watch never ends by itself: the deadline does
  v1::WatchMissionsRequest req;
  auto reader = stub->Watch(&ctx, req);
  std::vector<v1::MissionEvent> out;
  v1::MissionEvent e;
  while (reader->Read(&e)) out.push_back(e);
  reader->Finish();
  return out;
}

std::string Sqlite(const std::string& db, const std::string& sql) {
  util::SpawnOptions o;
  o.out = util::Stream::kFile;
  o.out_path = db + ".sqlite-out";
  auto p = util::Subprocess::Spawn({"/usr/bin/sqlite3", db, sql}, o);
  if (!p.ok()) return "cannot run sqlite3: " + std::string(p.status().message());
  p->Wait();
  auto text = util::ReadTextFile(o.out_path);
  return text.ok() ? *text : "";
}

TEST(Faults, Kill9EachServiceDuringAMission) {
  const Files f = MakeFiles();
  // The cell's LUT from lut-job's cache, as `ilot up` gets it.
  const std::string cache = f.dir + "/luts";
  testing::ServiceProcess lut_job(ILOT_BIN_DIR "/lut-job", {"--cache", cache});
  ASSERT_TRUE(lut_job.Start()) << lut_job.log();
  const v1::SubmitBuildResponse built = SubmitBuild(lut_job.address(), ScaraBuild(0.05));
  const v1::JobProgress done = WaitJob(lut_job.address(), built.job_id());
  ASSERT_EQ(done.state(), v1::JobProgress::STATE_DONE) << done.DebugString() << lut_job.log();
  testing::CellConfig config;
  config.scenario = f.scenario;
  config.lut = done.lut().path();
  config.planning_robot = kPlanningRobot;
  config.grid = kCoarseGrid;
  config.db = f.dir + "/cell.db";
  config.mission_args = {"--move-timeout-s", "600", "--dwell-s", "0.3"};
  testing::CellProcesses cell(config);
  ASSERT_TRUE(cell.Start()) << cell.Logs();
  const std::string sim = cell.sim->address();
  Watcher watcher(cell.mission->address());
  mes::MesClient mes(testing::Channel(cell.mission->address(), "mes"));

  std::set<uint64_t> accepted;
  auto submit = [&](int n) {
    v1::SubmitMissionRequest req;
    for (int t = 0; t < 2; ++t) {
      auto* task = req.add_tasks();
      task->mutable_pick()->set_station("pick");
      task->mutable_place()->set_station("place");
    }
    req.set_idempotency_key("fault-" + std::to_string(n));
    auto r = mes.Submit(req);
    ASSERT_TRUE(r.ok()) << r.status();
    accepted.insert(r->mission().id());
  };
  // The supervised loop works: the robot runs its cycle (before any mission takes it over).
  ASSERT_TRUE(WaitTruth(sim, seconds(30), [](const auto& t) { return Moving(t.controller()); }))
      << "the robot never moved\n"
      << MonitorState(cell.monitor->address()) << cell.Logs();
  submit(0);
  submit(1);

  // Robot stopped: held by the simulator and not moving. The flag the kill must raise is not
  // raised before it (a stop that was on already proves nothing).
  struct Case {
    const char* service;
    const char* flag;  // "supervisor_timeout", "protective_stop" or nullptr: no stop required
    double within_ms;  // the deadline plus a loaded CI's polling
  };
  auto flag_of = [](const v1::ControllerState& s, const char* flag) {
    return std::string(flag) == "supervisor_timeout" ? s.supervisor_timeout() : s.protective_stop();
  };
  const Case cases[] = {
      {"safety-monitor", "supervisor_timeout", 400},  // ilot-sim's supervisor deadline: 100 ms
      {"perception", "protective_stop", 1500},  // the monitor's watchdogs: 3 periods of an input
      {"cspace", nullptr, 0},
      {"planning", nullptr, 0},
      {"mission", nullptr, 0},
      {"ilot-sim", nullptr, 0},
      {"lut-job", nullptr, 0},  // killed mid-build (a finer LUT)
  };
  int round = 2;
  uint64_t running_at_kill = 0;  // the mission RUNNING when the mission service was killed
  for (const Case& c : cases) {
    SCOPED_TRACE(c.service);
    testing::ServiceProcess* p = std::string(c.service) == "lut-job" ? &lut_job : nullptr;
    for (const auto& [name, proc] : cell.All()) {
      if (name == c.service) p = proc;
    }
    ASSERT_NE(p, nullptr);
    if (p == &lut_job) {  // a build running when it dies
      const v1::SubmitBuildResponse r = SubmitBuild(lut_job.address(), ScaraBuild(0.02));
      EXPECT_FALSE(r.cached());
      std::this_thread::sleep_for(milliseconds(300));
    }
    bool moving = false;
    if (c.flag != nullptr) {
      ASSERT_TRUE(WaitTruth(sim, seconds(30),
                            [&](const auto& t) { return !flag_of(t.controller(), c.flag); }))
          << c.flag << " set before the kill\n"
          << MonitorState(cell.monitor->address()) << cell.Logs();
      moving = Moving(Truth(sim).controller());
    }
    if (std::string(c.service) == "mission") {  // kill it while a mission runs
      const auto start = Clock::now();
      while (running_at_kill == 0 && Clock::now() - start < seconds(30)) {
        for (const v1::Mission& m : List(cell.mission->address())) {
          if (m.state() == v1::MISSION_STATE_RUNNING) running_at_kill = m.id();
        }
        if (running_at_kill == 0) std::this_thread::sleep_for(milliseconds(50));
      }
      EXPECT_NE(running_at_kill, 0u) << "no mission running before the kill\n" << cell.Logs();
    }
    p->Stop(SIGKILL);
    if (c.flag != nullptr) {
      double ms = 0;
      const bool stopped = WaitTruth(
          sim, seconds(5),
          [&](const auto& t) { return flag_of(t.controller(), c.flag) && !Moving(t.controller()); },
          &ms);
      EXPECT_TRUE(stopped) << "robot not stopped\n" << cell.Logs();
      EXPECT_LT(ms, c.within_ms);
      std::printf(
          "{\"killed\": \"%s\", \"robot_moving_before\": %s, \"held_by\": \"%s\", "
          "\"robot_stopped_ms\": %.0f}\n",
          c.service, moving ? "true" : "false", c.flag, ms);
    }
    ASSERT_TRUE(p->Restart()) << "restart failed\n" << cell.Logs();
    // A mission accepted while the cell recovers (Submit retries while UNAVAILABLE).
    submit(round++);
  }
  // The cell is whole again: the stops are released by themselves (no reset required here).
  EXPECT_TRUE(WaitTruth(sim, seconds(60),
                        [](const auto& t) {
                          return !t.controller().supervisor_timeout() &&
                                 !t.controller().protective_stop();
                        }))
      << "the cell did not recover\n"
      << MonitorState(cell.monitor->address()) << cell.Logs();

  // Nothing lost: every accepted mission is there, in a state the restart rule allows.
  auto stub = v1::MissionService::NewStub(testing::Channel(cell.mission->address(), "ops"));
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::ListMissionsResponse list;
    ASSERT_TRUE(stub->List(&ctx, {}, &list).ok());
    std::set<uint64_t> listed;
    for (const v1::Mission& m : list.missions()) {
      listed.insert(m.id());
      EXPECT_NE(m.state(), v1::MISSION_STATE_UNSPECIFIED);
    }
    for (uint64_t id : accepted) EXPECT_TRUE(listed.count(id)) << "mission " << id << " lost";
  }
  const std::vector<v1::MissionEvent> events = AllEvents(cell.mission->address());
  ASSERT_FALSE(events.empty());
  std::map<uint64_t, std::vector<v1::MissionEvent>> by_mission;
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].header().sequence(), i + 1) << "gap or duplicate at event " << i;
    by_mission[events[i].mission_id()].push_back(events[i]);
  }
  bool recovered = false;
  for (uint64_t id : accepted) {
    const auto& ev = by_mission[id];
    ASSERT_FALSE(ev.empty()) << "mission " << id;
    EXPECT_EQ(ev.front().type(), v1::MISSION_EVENT_TYPE_SUBMITTED) << "mission " << id;
    int submitted = 0;
    for (const auto& e : ev) {
      submitted += e.type() == v1::MISSION_EVENT_TYPE_SUBMITTED;
      recovered |= id == running_at_kill && e.type() == v1::MISSION_EVENT_TYPE_RECOVERED;
    }
    EXPECT_EQ(submitted, 1) << "mission " << id << ": a retried Submit made a second one";
    // Its state now is the state after its last event.
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::GetMissionRequest g;
    g.set_id(id);
    v1::Mission m;
    ASSERT_TRUE(stub->Get(&ctx, g, &m).ok());
    EXPECT_EQ(m.state(), ev.back().state()) << "mission " << id;
  }
  // The mission running when its service was killed: RECOVERED (the restart rule).
  EXPECT_TRUE(recovered) << "mission " << running_at_kill
                         << ": no RECOVERED event after kill -9 of the mission service";
  // The MES watcher saw the same sequence through its reconnects, none twice.
  std::this_thread::sleep_for(milliseconds(500));
  watcher.Stop();
  const std::vector<uint64_t> seen = watcher.seen();
  ASSERT_GE(seen.size(), events.size());
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], i + 1) << "watcher event " << i;
  EXPECT_GE(watcher.reconnects(), 1);

  // Integrity of what is on disk, after a clean stop of the mission service.
  EXPECT_EQ(cell.mission->Stop(SIGTERM) & 0x7f, 0) << cell.mission->log();
  EXPECT_EQ(Sqlite(f.dir + "/cell.db", "PRAGMA integrity_check;"), "ok\n");
  // The LUT cache after kill -9 mid-build: intact, and the cell's LUT is still a verified hit.
  ExpectCacheIntact(cache);
  EXPECT_TRUE(SubmitBuild(lut_job.address(), ScaraBuild(0.05)).cached()) << lut_job.log();
  EXPECT_TRUE(lut::LutFile::Open(done.lut().path()).ok());
}

}  // namespace
}  // namespace ilot
