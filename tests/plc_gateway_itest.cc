// The PLC gateway as a process, in front of a real mission service (alone, with no safety
// monitor: nothing may start, so a mission stays QUEUED where the requests put it), driven by
// real Modbus clients: Debian's `mbpoll` and libmodbus in C++.
//  - a request written with mbpoll (request block + counter) creates one mission with the right
//    tasks, priority and key; the handshake ack, mission id and state are read back (mbpoll and
//    libmodbus); writing the same counter again, also after a gateway restart, makes no second
//    mission;
//  - bad writes (station index out of range, cycles 0 or over the limit, a request without a
//    place, an unmapped or read-only address, coils, another unit id, a command out of range) are
//    answered with the Modbus exception the register map names, change no register, and create
//    no mission (checked with the mission service's List);
//  - the command register cancels the last mission; the heartbeat counts; without a safety
//    monitor the stop flag is 1 and the override 0 (fail-safe);
//  - with a stand-in safety monitor (Risk samples the test sets): the registers carry its speed
//    override, stop flag and nearest separation, and follow a mission that starts (RUNNING) and
//    then aborts (no planning: its move times out) through the Watch stream.
#include <errno.h>
#include <gtest/gtest.h>
#include <modbus.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "ilot/rpc/server.h"
#include "ilot/util/subprocess.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
constexpr char kScenario[] = "scenarios/scara-table.yaml";  // stations: 1 pick, 2 place

// Input register addresses (clients/plc_gateway/README.md); the test uses the documented
// numbers, not the gateway's header, so that a change of the map breaks it.
constexpr int kHeartbeat = 0, kAck = 1, kRequestStatus = 2, kIdHigh = 3, kIdLow = 4,
              kMissionState = 5, kTaskCount = 7, kRobotState = 8, kOverride = 9, kStop = 11,
              kSeparationMm = 12, kError = 13, kLinks = 14, kInputCount = 15;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct MbpollRun {
  int exit_code = -1;
  std::string output;
};

// Runs Debian's mbpoll against the gateway (TCP, unit 1, PDU addressing) once.
MbpollRun Mbpoll(int port, std::vector<std::string> args, const std::string& dir) {
  std::vector<std::string> argv = {"/usr/bin/mbpoll",   "-m", "tcp", "-a", "1", "-0", "-1", "-p",
                                   std::to_string(port)};
  argv.insert(argv.end(), args.begin(), args.end());
  util::SpawnOptions o;
  o.out = util::Stream::kFile;
  o.out_path = dir + "/mbpoll.out";
  o.err = util::Stream::kFile;
  o.err_path = dir + "/mbpoll.err";
  auto p = util::Subprocess::Spawn(argv, o);
  EXPECT_TRUE(p.ok()) << p.status();
  if (!p.ok()) return {};
  MbpollRun r;
  r.exit_code = p->Wait().exit_code();
  r.output = ReadFile(o.out_path) + ReadFile(o.err_path);
  return r;
}

// mbpoll's "[address]: \tvalue" lines.
std::map<int, int> MbpollValues(const std::string& out) {
  std::map<int, int> v;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    int a = 0, x = 0;
    if (std::sscanf(line.c_str(), "[%d]: %d", &a, &x) == 2) v[a] = x;
  }
  return v;
}

class Gateway {
 public:
  Gateway(std::string mission, std::string dir)
      : mission_(std::move(mission)), dir_(std::move(dir)) {}
  bool Start() {
    int unused = 0;
    if (!testing::FreePorts(&port_, &unused)) return false;
    log_ = dir_ + "/gateway" + std::to_string(starts_++) + ".log";
    util::SpawnOptions o;
    o.err = util::Stream::kFile;
    o.err_path = log_;
    auto p = util::Subprocess::Spawn(
        {ILOT_BIN_DIR "/ilot-plc-gateway", "--scenario", kScenario, "--listen-modbus",
         "127.0.0.1:" + std::to_string(port_), "--mission", mission_, "--tls-dir",
         testing::TlsDir(), "--gateway-id", "itest"},
        o);
    if (!p.ok()) return false;
    proc_ = std::move(*p);
    for (int i = 0; i < 200; ++i) {
      if (proc_.TryWait()) return false;
      modbus_t* ctx = modbus_new_tcp("127.0.0.1", port_);
      const bool up = modbus_connect(ctx) == 0;
      modbus_free(ctx);
      if (up) return true;
      std::this_thread::sleep_for(milliseconds(50));
    }
    return false;
  }
  int Stop() {
    if (proc_.reaped()) return -1;
    proc_.Kill(SIGTERM);
    return proc_.Wait().exit_code();
  }
  int port() const { return port_; }
  std::string log() const { return ReadFile(log_); }

 private:
  std::string mission_, dir_, log_;
  util::Subprocess proc_;
  int port_ = 0, starts_ = 0;
};

// A libmodbus client connected to the gateway (unit 1).
class Plc {
 public:
  explicit Plc(int port) : ctx_(modbus_new_tcp("127.0.0.1", port)) {
    modbus_set_slave(ctx_, 1);
    modbus_set_response_timeout(ctx_, 2, 0);
    connected_ = modbus_connect(ctx_) == 0;
  }
  ~Plc() {
    modbus_close(ctx_);
    modbus_free(ctx_);
  }
  bool connected() const { return connected_; }
  modbus_t* ctx() { return ctx_; }
  std::vector<uint16_t> Inputs() {
    std::vector<uint16_t> v(kInputCount);
    EXPECT_EQ(modbus_read_input_registers(ctx_, 0, kInputCount, v.data()), kInputCount)
        << modbus_strerror(errno);
    return v;
  }
  std::vector<uint16_t> Holding() {
    std::vector<uint16_t> v(6);
    EXPECT_EQ(modbus_read_registers(ctx_, 0, 6, v.data()), 6) << modbus_strerror(errno);
    return v;
  }
  // Waits until the ack register shows `counter`; the input registers then.
  std::vector<uint16_t> AwaitAck(uint16_t counter) {
    std::vector<uint16_t> in;
    for (int i = 0; i < 200; ++i) {
      in = Inputs();
      if (in[kAck] == counter && in[kRequestStatus] >= 2) return in;
      std::this_thread::sleep_for(milliseconds(50));
    }
    ADD_FAILURE() << "no ack of request " << counter;
    return in;
  }
  // A write expected to be refused with `exception` (a Modbus exception code).
  void ExpectRefused(int rc, int exception, const std::string& what) {
    EXPECT_EQ(rc, -1) << what;
    EXPECT_EQ(errno, MODBUS_ENOBASE + exception) << what << ": " << modbus_strerror(errno);
  }

 private:
  modbus_t* ctx_;
  bool connected_ = false;
};

std::vector<v1::Mission> List(v1::MissionService::Stub& stub) {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(5));
  v1::ListMissionsResponse resp;
  const grpc::Status st = stub.List(&ctx, {}, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return {resp.missions().begin(), resp.missions().end()};
}

TEST(PlcGateway, MissionsFromModbusRegisters) {
  const std::string dir = testing::FreshTempDir("plc_gateway_itest");
  int safety_port = 0, unused = 0;
  ASSERT_TRUE(testing::FreePorts(&safety_port, &unused));
  testing::CellConfig config;
  config.scenario = kScenario;
  config.db = dir + "/cell.db";
  config.sim = false;
  config.perception = false;
  config.cspace = false;
  config.planning = false;
  config.safety_monitor = false;
  config.safety_address = "127.0.0.1:" + std::to_string(safety_port);
  testing::CellProcesses cell(config);
  ASSERT_TRUE(cell.Start()) << cell.Logs();
  testing::ServiceProcess& mission = *cell.mission;
  auto stub = v1::MissionService::NewStub(testing::Channel(mission.address(), "ops"));
  Gateway gateway(mission.address(), dir);
  ASSERT_TRUE(gateway.Start()) << gateway.log();

  // 1. A request by mbpoll: pick = station 1, place = station 2, 2 cycles, priority 10,
  //    counter 1 (holding registers 0..4).
  MbpollRun w =
      Mbpoll(gateway.port(), {"-t", "4", "-r", "0", "127.0.0.1", "1", "2", "2", "10", "1"}, dir);
  ASSERT_EQ(w.exit_code, 0) << w.output << gateway.log();
  Plc plc(gateway.port());
  ASSERT_TRUE(plc.connected());
  auto in = plc.AwaitAck(1);
  EXPECT_EQ(in[kRequestStatus], 2) << gateway.log();  // accepted
  EXPECT_EQ(in[kError], 0);
  const uint64_t id = (uint64_t{in[kIdHigh]} << 16) | in[kIdLow];
  EXPECT_GT(id, 0u);
  EXPECT_EQ(in[kMissionState], v1::MISSION_STATE_QUEUED);
  EXPECT_EQ(in[kTaskCount], 2);
  // The same registers through mbpoll (input registers 0..14).
  MbpollRun r = Mbpoll(gateway.port(), {"-t", "3", "-r", "0", "-c", "15", "127.0.0.1"}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto values = MbpollValues(r.output);
  EXPECT_EQ(values[kAck], 1) << r.output;
  EXPECT_EQ(values[kIdLow], static_cast<int>(id & 0xFFFF));
  EXPECT_EQ(values[kMissionState], v1::MISSION_STATE_QUEUED);

  auto missions = List(*stub);
  ASSERT_EQ(missions.size(), 1u);
  const v1::Mission& m = missions[0];
  EXPECT_EQ(m.id(), id);
  EXPECT_EQ(m.state(), v1::MISSION_STATE_QUEUED);
  EXPECT_EQ(m.priority(), 10);
  EXPECT_EQ(m.idempotency_key(), "itest/1");
  ASSERT_EQ(m.tasks_size(), 2);
  for (const v1::TaskStatus& t : m.tasks()) {
    EXPECT_EQ(t.pick_station(), "pick");
    EXPECT_EQ(t.place_station(), "place");
  }
  EXPECT_EQ(m.submitted_by(), "plc");

  // 2. The same counter again: no second mission.
  w = Mbpoll(gateway.port(), {"-t", "4", "-r", "0", "127.0.0.1", "1", "2", "2", "10", "1"}, dir);
  EXPECT_EQ(w.exit_code, 0) << w.output;
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(List(*stub).size(), 1u);

  // 3. Bad writes by mbpoll: station 3 of 2 (illegal data value), an unmapped address (illegal
  //    data address). mbpoll reports the exception and fails.
  w = Mbpoll(gateway.port(), {"-t", "4", "-r", "0", "127.0.0.1", "3", "2", "1", "0", "2"}, dir);
  EXPECT_NE(w.exit_code, 0) << w.output;
  EXPECT_NE(w.output.find("Illegal data value"), std::string::npos) << w.output;
  w = Mbpoll(gateway.port(), {"-t", "4", "-r", "20", "127.0.0.1", "1"}, dir);
  EXPECT_NE(w.exit_code, 0) << w.output;
  EXPECT_NE(w.output.find("Illegal data address"), std::string::npos) << w.output;

  // 4. Bad writes by libmodbus: each answered with its exception, nothing applied.
  const auto before = plc.Holding();
  EXPECT_EQ(before, (std::vector<uint16_t>{1, 2, 2, 10, 1, 0}));
  const std::vector<std::pair<std::vector<uint16_t>, const char*>> bad_blocks = {
      {{1, 2, 0, 0, 2}, "cycles 0"},
      {{1, 2, 101, 0, 2}, "cycles over the limit"},
      {{1, 0, 1, 0, 2}, "no place"},
      {{0, 2, 1, 0, 2}, "no pick"},
      {{1, 3, 1, 0, 2}, "place station out of range"},
      {{1, 2, 1, 101, 2}, "priority over 100"}};
  for (const auto& [block, what] : bad_blocks) {
    plc.ExpectRefused(modbus_write_registers(plc.ctx(), 0, 5, block.data()),
                      MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE, what);
  }
  plc.ExpectRefused(modbus_write_register(plc.ctx(), 5, 9), MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE,
                    "command 9");
  plc.ExpectRefused(modbus_write_register(plc.ctx(), 6, 1), MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS,
                    "register 6 (unmapped)");
  const uint16_t two[2] = {1, 1};
  plc.ExpectRefused(modbus_write_registers(plc.ctx(), 5, 2, two),
                    MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS, "registers 5..6");
  plc.ExpectRefused(modbus_write_bit(plc.ctx(), 0, 1), MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS,
                    "coil 0");
  uint16_t sink[16];
  plc.ExpectRefused(modbus_read_input_registers(plc.ctx(), 1, kInputCount, sink),
                    MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS, "input registers 1..15");
  modbus_set_slave(plc.ctx(), 7);
  plc.ExpectRefused(modbus_write_register(plc.ctx(), 4, 2), MODBUS_EXCEPTION_GATEWAY_TARGET,
                    "unit 7");
  modbus_set_slave(plc.ctx(), 1);
  EXPECT_EQ(plc.Holding(), before);
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(List(*stub).size(), 1u) << "a bad write created a mission";
  in = plc.Inputs();
  EXPECT_EQ(in[kAck], 1);

  // 5. A second request by libmodbus (place -> pick, 1 cycle, counter 2), then the command
  //    register (3 = cancel) cancels it.
  const uint16_t block[5] = {2, 1, 1, 0, 2};
  ASSERT_EQ(modbus_write_registers(plc.ctx(), 0, 5, block), 5) << modbus_strerror(errno);
  in = plc.AwaitAck(2);
  EXPECT_EQ(in[kRequestStatus], 2) << gateway.log();
  const uint64_t id2 = (uint64_t{in[kIdHigh]} << 16) | in[kIdLow];
  EXPECT_GT(id2, id);
  EXPECT_EQ(in[kTaskCount], 1);
  ASSERT_EQ(modbus_write_register(plc.ctx(), 5, 3), 1) << modbus_strerror(errno);  // cancel
  bool cancelled = false;
  for (int i = 0; i < 100 && !cancelled; ++i) {
    cancelled = plc.Inputs()[kMissionState] == v1::MISSION_STATE_CANCELLED;
    if (!cancelled) std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_TRUE(cancelled) << gateway.log();
  missions = List(*stub);
  ASSERT_EQ(missions.size(), 2u);
  EXPECT_EQ(missions[1].state(), v1::MISSION_STATE_CANCELLED);
  EXPECT_EQ(missions[1].tasks(0).pick_station(), "place");
  EXPECT_EQ(missions[0].state(), v1::MISSION_STATE_QUEUED);

  // 6. Heartbeat counts; no safety monitor: stop 1, override 0.
  const uint16_t hb = plc.Inputs()[kHeartbeat];
  std::this_thread::sleep_for(milliseconds(350));
  in = plc.Inputs();
  EXPECT_GE(static_cast<uint16_t>(in[kHeartbeat] - hb), 2);
  EXPECT_EQ(in[kStop], 1);
  EXPECT_EQ(in[kOverride], 0);

  // 7. A restarted gateway (registers reset) and a PLC that writes its last request again: the
  //    same key, the mission it made, no new one.
  EXPECT_EQ(gateway.Stop(), 0) << gateway.log();
  ASSERT_TRUE(gateway.Start()) << gateway.log();
  Plc plc2(gateway.port());
  ASSERT_TRUE(plc2.connected());
  ASSERT_EQ(modbus_write_registers(plc2.ctx(), 0, 5, block), 5) << modbus_strerror(errno);
  in = plc2.AwaitAck(2);
  EXPECT_EQ(in[kRequestStatus], 2) << gateway.log();
  EXPECT_EQ((uint64_t{in[kIdHigh]} << 16) | in[kIdLow], id2);
  EXPECT_EQ(in[kMissionState], v1::MISSION_STATE_CANCELLED);
  EXPECT_EQ(List(*stub).size(), 2u);
  EXPECT_NE(gateway.log().find("already made by this key"), std::string::npos) << gateway.log();
  EXPECT_EQ(gateway.Stop(), 0);
}

// The safety monitor's stand-in: Risk samples at 50 Hz with the override, stop and separation
// the test sets; Decisions with the stop's reason.
class FakeSafety final : public v1::SafetyMonitorService::Service {
 public:
  FakeSafety() {
    rpc::ServerOptions o;
    o.name = "fake-safety";
    o.credentials = testing::Credentials("safety-monitor");
    auto server = rpc::Server::Start(o, {this});
    EXPECT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
  }
  ~FakeSafety() override {
    stop_ = true;
    server_->Shutdown(milliseconds(200));
  }
  std::string address() const { return server_->address(); }
  void Set(double override_value, bool stop, double separation_m) {
    override_milli_ = static_cast<int>(override_value * 1000);
    protective_stop_ = stop;
    separation_mm_ = static_cast<int>(separation_m * 1000);
  }
  grpc::Status Risk(grpc::ServerContext* ctx, const v1::SubscribeRiskRequest*,
                    grpc::ServerWriter<v1::RiskSample>* w) override {
    for (uint64_t seq = 1; !stop_ && !ctx->IsCancelled(); ++seq) {
      v1::RiskSample s;
      s.mutable_header()->set_sequence(seq);
      s.set_protective_stop(protective_stop_);
      s.set_speed_override(override_milli_ / 1000.0);
      v1::ControlPointRisk* p = s.add_points();
      p->set_name("effector");
      p->set_separation_m(separation_mm_ / 1000.0);
      if (!w->Write(s)) break;
      std::this_thread::sleep_for(milliseconds(20));
    }
    return grpc::Status::OK;
  }
  grpc::Status Decisions(grpc::ServerContext* ctx, const v1::SubscribeDecisionsRequest*,
                         grpc::ServerWriter<v1::SafetyDecision>* w) override {
    bool last = false;
    for (uint64_t seq = 1; !stop_ && !ctx->IsCancelled();) {
      if (protective_stop_ != last) {
        last = protective_stop_;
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
  std::unique_ptr<rpc::Server> server_;
  std::atomic<bool> stop_{false}, protective_stop_{false};
  std::atomic<int> override_milli_{1000}, separation_mm_{2000};
};

// Polls the input registers until `done` holds for them (at most `timeout`).
template <typename Pred>
std::vector<uint16_t> AwaitInputs(Plc& plc, Pred done, seconds timeout = seconds(10)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  std::vector<uint16_t> in = plc.Inputs();
  while (!done(in) && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(milliseconds(50));
    in = plc.Inputs();
  }
  return in;
}

TEST(PlcGateway, CarriesTheSafetyMonitorAndFollowsAMission) {
  const std::string dir = testing::FreshTempDir("plc_gateway_safety_itest");
  FakeSafety safety;
  safety.Set(0.5, false, 0.8);
  int planning_port = 0, unused = 0;
  ASSERT_TRUE(testing::FreePorts(&planning_port, &unused));
  const std::string nobody = "127.0.0.1:" + std::to_string(planning_port);
  testing::CellConfig config;
  config.scenario = kScenario;
  config.db = dir + "/cell.db";
  config.sim = false;
  config.perception = false;
  config.cspace = false;
  config.planning = false;
  config.safety_monitor = false;
  config.safety_address = safety.address();
  config.mission_args = {"--planning",   nobody, "--controller",     nobody, "--cspace", nobody,
                         "--perception", nobody, "--move-timeout-s", "1"};
  testing::CellProcesses cell(config);
  ASSERT_TRUE(cell.Start()) << cell.Logs();
  testing::ServiceProcess& mission = *cell.mission;
  auto stub = v1::MissionService::NewStub(testing::Channel(mission.address(), "ops"));
  Gateway gateway(mission.address(), dir);
  ASSERT_TRUE(gateway.Start()) << gateway.log();
  Plc plc(gateway.port());
  ASSERT_TRUE(plc.connected());

  // The safety monitor's values in the registers.
  auto in = AwaitInputs(plc, [](const auto& v) { return v[kOverride] == 500; });
  EXPECT_EQ(in[kOverride], 500) << gateway.log() << mission.log();
  EXPECT_EQ(in[kStop], 0);
  EXPECT_EQ(in[kSeparationMm], 800);
  EXPECT_EQ(in[kLinks] & 3, 3);  // telemetry fresh, safety connected
  safety.Set(0.0, true, 0.3);
  in = AwaitInputs(plc, [](const auto& v) { return v[kStop] == 1; });
  EXPECT_EQ(in[kStop], 1);
  EXPECT_EQ(in[kOverride], 0);
  EXPECT_EQ(in[kRobotState], 3);  // protective stop
  EXPECT_EQ(in[kSeparationMm], 300);
  safety.Set(1.0, false, 2.5);
  in = AwaitInputs(plc, [](const auto& v) { return v[kStop] == 0 && v[kOverride] == 1000; });
  EXPECT_EQ(in[kStop], 0);
  EXPECT_EQ(in[kSeparationMm], 2500);

  // A request: the mission starts (nothing stops it) and, with no planning to move the robot,
  // aborts once its move times out; the registers follow it.
  const uint16_t block[5] = {1, 2, 1, 0, 1};
  ASSERT_EQ(modbus_write_registers(plc.ctx(), 0, 5, block), 5) << modbus_strerror(errno);
  in = plc.AwaitAck(1);
  EXPECT_EQ(in[kRequestStatus], 2) << gateway.log();
  const uint64_t id = (uint64_t{in[kIdHigh]} << 16) | in[kIdLow];
  in = AwaitInputs(
      plc, [](const auto& v) { return v[kMissionState] == v1::MISSION_STATE_ABORTED; },
      seconds(20));
  EXPECT_EQ(in[kMissionState], v1::MISSION_STATE_ABORTED) << mission.log();
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(5));
  v1::GetMissionRequest get;
  get.set_id(id);
  v1::Mission m;
  ASSERT_TRUE(stub->Get(&ctx, get, &m).ok());
  EXPECT_EQ(m.state(), v1::MISSION_STATE_ABORTED);
  EXPECT_GE(m.tasks(0).attempts(), 1u);  // it did start
  // A command on a finished mission: refused by the service, error code 4 in the registers.
  ASSERT_EQ(modbus_write_register(plc.ctx(), 5, 1), 1) << modbus_strerror(errno);  // hold
  in = AwaitInputs(plc, [](const auto& v) { return v[kError] == 4; });
  EXPECT_EQ(in[kError], 4) << gateway.log();
  EXPECT_EQ(gateway.Stop(), 0);
}

}  // namespace
}  // namespace ilot
