// ilot-sim as a real process with its default supervision (100 ms): the robot is held until its
// supervisor's first command, moves while heartbeats arrive, and is held again (latched, counted
// in /metrics) once they stop; a command clears it. InjectFault is for ops only and silences the
// named sensor on the Sensors stream for the simulated time asked.
#include <gtest/gtest.h>

#include <thread>

#include "ilot/rpc/client.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/sim.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
constexpr char kScenario[] = "scenarios/scara-table.yaml";

v1::ControllerState GetState(v1::ControllerService::Stub& stub) {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(10));
  v1::ControllerState s;
  EXPECT_TRUE(stub.GetState(&ctx, {}, &s).ok());
  return s;
}

std::vector<double> Positions(const v1::ControllerState& s) {
  return {s.positions_rad_or_m().begin(), s.positions_rad_or_m().end()};
}

double Timeouts(int metrics_port) {
  const std::string m = testing::HttpGet(metrics_port, "/metrics");
  const std::string key = "\nilot_controller_supervisor_timeouts_total ";
  const auto at = m.find(key);
  return at == std::string::npos ? -1 : std::stod(m.substr(at + key.size()));
}

TEST(SimSupervision, HoldsTheRobotWhenItsSupervisorFallsSilent) {
  testing::ServiceProcess sim(ILOT_BIN_DIR "/ilot-sim", {"--scenario", kScenario});
  ASSERT_TRUE(sim.Start()) << sim.log();
  // As the safety monitor would (role service).
  auto stub = v1::ControllerService::NewStub(testing::Channel(sim.address(), "safety-monitor"));

  const v1::ControllerState start = GetState(*stub);
  EXPECT_TRUE(start.supervisor_timeout());
  EXPECT_EQ(start.supervisor_timeout_reason(), "no command from the supervisor yet");
  EXPECT_EQ(start.supervisor_deadline_ns(), 100'000'000);
  EXPECT_EQ(start.last_command_age_ns(), -1);
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(Positions(GetState(*stub)), Positions(start));  // the cycle waits for a supervisor

  // Heartbeats every 20 ms for half a second: the scenario's cycle runs.
  v1::ControllerState state;
  for (uint64_t i = 1; i <= 25; ++i) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::HeartbeatRequest hb;
    hb.set_sequence(i);
    ASSERT_TRUE(stub->Heartbeat(&ctx, hb, &state).ok());
    std::this_thread::sleep_for(milliseconds(20));
  }
  EXPECT_NE(Positions(state), Positions(start));

  // Silence: held within the deadline (plus a step), latched and counted.
  std::this_thread::sleep_for(milliseconds(400));
  const v1::ControllerState held = GetState(*stub);
  EXPECT_TRUE(held.supervisor_timeout());
  EXPECT_NE(held.supervisor_timeout_reason().find("deadline 100.0 ms"), std::string::npos)
      << held.supervisor_timeout_reason();
  EXPECT_GE(held.last_command_age_ns(), 400'000'000);
  std::this_thread::sleep_for(milliseconds(200));
  EXPECT_EQ(Positions(GetState(*stub)), Positions(held));
  EXPECT_GE(Timeouts(sim.metrics_port()), 1.0);
  EXPECT_NE(sim.log().find("supervisor stop: no command for"), std::string::npos) << sim.log();

  // A command (here a speed override computed from the held state's sample) clears it.
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::SpeedOverrideRequest o;
    o.set_factor(1.0);
    o.set_source_time_unix_ns(held.source_time_unix_ns());
    ASSERT_TRUE(stub->SetSpeedOverride(&ctx, o, &state).ok());
  }
  EXPECT_FALSE(state.supervisor_timeout());
  EXPECT_EQ(state.last_command_source_time_unix_ns(), held.source_time_unix_ns());
  EXPECT_GE(state.last_command_receive_time_unix_ns(), held.source_time_unix_ns());
  EXPECT_NE(testing::HttpGet(sim.metrics_port(), "/metrics")
                .find("ilot_controller_command_latency_seconds_count 1"),
            std::string::npos);
}

TEST(SimSupervision, InjectFaultSilencesASensorForOpsOnly) {
  testing::ServiceProcess sim(ILOT_BIN_DIR "/ilot-sim",
                              {"--scenario", kScenario, "--supervisor-deadline-ms", "0"});
  ASSERT_TRUE(sim.Start()) << sim.log();
  v1::InjectFaultRequest req;
  req.set_sensor("tof_top");
  req.set_silent_for_s(0.5);
  v1::InjectFaultResponse resp;
  {
    auto as_service = v1::SimService::NewStub(testing::Channel(sim.address(), "planning"));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    EXPECT_EQ(as_service->InjectFault(&ctx, req, &resp).error_code(),
              grpc::StatusCode::PERMISSION_DENIED);
  }
  auto stub = v1::SimService::NewStub(testing::Channel(sim.address()));  // ops
  grpc::ClientContext sctx;
  rpc::SetDeadline(sctx, seconds(30));
  auto sensors = stub->Sensors(&sctx, {});
  v1::SensorInput in;
  int64_t last_before = 0;
  while (last_before == 0 && sensors->Read(&in)) {
    if (in.has_frame()) last_before = in.frame().header().source_time_unix_ns();
  }
  ASSERT_GT(last_before, 0);
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    const grpc::Status st = stub->InjectFault(&ctx, req, &resp);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::InjectFaultRequest bad = req;
    bad.set_sensor("nope");
    const grpc::Status st = stub->InjectFault(&ctx, bad, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("'nope'"), std::string::npos) << st.error_message();
  }
  const int64_t until = resp.silent_until_unix_ns();
  EXPECT_GT(until, last_before);
  // The frames after it: those stamped up to the injection's simulated time (until - 0.5 s),
  // maybe still queued, then none before `until`.
  int64_t next = 0;
  int joint_states_in_silence = 0;
  while (sensors->Read(&in)) {
    if (in.has_joint_state() && in.joint_state().header().source_time_unix_ns() < until)
      ++joint_states_in_silence;
    if (!in.has_frame()) continue;
    const int64_t t = in.frame().header().source_time_unix_ns();
    if (t > until - 500'000'000 && t < until) {  // after the injection's simulated time
      ADD_FAILURE() << "frame at " << t << " inside the silence ending at " << until;
    }
    if (t >= until) {
      next = t;
      break;
    }
  }
  sctx.TryCancel();
  EXPECT_GE(next, until);
  EXPECT_LT(next, until + 100'000'000);    // tof_top at 15 Hz resumes on its own schedule
  EXPECT_GT(joint_states_in_silence, 30);  // the joint states went on
}

}  // namespace
}  // namespace ilot
