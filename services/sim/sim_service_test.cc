// SimServiceImpl on a simulated clock: the stepping thread sleeps on the injected clock, steps
// exactly when the clock reaches each step's due time (kStepNs / realtime factor), stamps on the
// clock's unix time, drops the debt when more than a second behind, and stops on Close; the
// controller service answers from the same simulator. The fail-safe supervision holds the robot
// until the first command and exactly when the deadline has passed, a command clears it; applied
// commands record their source-time latency; InjectFault silences a sensor (validated).
#include "sim_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include "ilot/util/clock.h"

namespace ilot::simsvc {
namespace {

constexpr int64_t kUnix0 = 1'700'000'000'000'000'000;

std::unique_ptr<scenario::CellSimulator> Sim() {
  auto scenario = scenario::Scenario::Load("scenarios/scara-table.yaml");
  EXPECT_TRUE(scenario.ok()) << scenario.status();
  auto sim = scenario::CellSimulator::Create(*scenario);
  EXPECT_TRUE(sim.ok()) << sim.status();
  return *std::move(sim);
}

int64_t TruthTime(SimServiceImpl& dut) {
  v1::TruthSnapshot t;
  EXPECT_TRUE(dut.GetTruth(nullptr, nullptr, &t).ok());
  return t.source_time_unix_ns();
}

double Counter(prometheus::Registry& registry, const std::string& name) {
  for (const auto& family : registry.Collect()) {
    if (family.name == name) return family.metric.at(0).counter.value;
  }
  ADD_FAILURE() << "no " << name;
  return -1;
}

double Overruns(prometheus::Registry& registry) {
  return Counter(registry, "ilot_sim_overruns_total");
}

prometheus::ClientMetric::Histogram Latency(prometheus::Registry& registry) {
  for (const auto& family : registry.Collect()) {
    if (family.name == "ilot_controller_command_latency_seconds")
      return family.metric.at(0).histogram;
  }
  ADD_FAILURE() << "no ilot_controller_command_latency_seconds";
  return {};
}

v1::ControllerState State(SimServiceImpl& dut) {
  v1::ControllerState s;
  EXPECT_TRUE(dut.controller().GetState(nullptr, nullptr, &s).ok());
  return s;
}

std::vector<double> Positions(const v1::ControllerState& s) {
  return {s.positions_rad_or_m().begin(), s.positions_rad_or_m().end()};
}

// One simulation step on the clock (realtime factor 1), the thread asleep again afterwards.
void Step(util::SimulatedClock& clock, int steps = 1) {
  for (int i = 0; i < steps; ++i) {
    clock.AdvanceNs(SimServiceImpl::kStepNs);
    clock.WaitForSleepers(1);
  }
}

TEST(SimService, StepsExactlyWhenTheInjectedClockSays) {
  util::SimulatedClock clock(0, kUnix0);
  prometheus::Registry registry;
  auto made = SimServiceImpl::Create(Sim(), {.realtime_factor = 2.0}, registry,
                                     clock);  // 2 simulated s per clock s
  ASSERT_TRUE(made.ok()) << made.status();
  SimServiceImpl& dut = **made;
  dut.Start();
  clock.WaitForSleepers(1);
  const int64_t step = SimServiceImpl::kStepNs;
  EXPECT_EQ(clock.NextDeadlineNs(), step / 2);
  EXPECT_EQ(TruthTime(dut), kUnix0);  // simulated t = 0 at the clock's unix time of Start

  clock.AdvanceNs(step / 2 - 1);  // not due yet: nothing happens
  EXPECT_EQ(clock.NextDeadlineNs(), step / 2);
  EXPECT_EQ(TruthTime(dut), kUnix0);

  clock.AdvanceNs(1);  // due: one step, then asleep until the next one
  clock.WaitForSleepers(1);
  EXPECT_EQ(clock.NextDeadlineNs(), step);
  EXPECT_EQ(TruthTime(dut), kUnix0 + step);

  // Two seconds behind: one step, the debt dropped (counted), pacing restarts from now, and
  // the unix time line skips the simulated time the debt stood for (2 s - half a step at 2x).
  EXPECT_EQ(Overruns(registry), 0.0);
  clock.AdvanceNs(2'000'000'000);
  clock.WaitForSleepers(1);
  const int64_t skipped = 2 * (2'000'000'000 - step / 2);
  EXPECT_EQ(TruthTime(dut), kUnix0 + 2 * step + skipped);
  EXPECT_EQ(Overruns(registry), 1.0);
  // The late step is the new origin, so the next one is due two steps (of the clock) from now.
  EXPECT_EQ(clock.NextDeadlineNs(), clock.MonotonicNs() + 2 * (step / 2));

  // The controller answers from the same simulator, on the same time base.
  v1::ControllerState state;
  ASSERT_TRUE(dut.controller().GetState(nullptr, nullptr, &state).ok());
  EXPECT_EQ(state.source_time_unix_ns(), kUnix0 + 2 * step + skipped);
  EXPECT_FALSE(state.protective_stop());
  v1::ProtectiveStopRequest stop;
  stop.set_engaged(true);
  ASSERT_TRUE(dut.controller().ProtectiveStop(nullptr, &stop, &state).ok());
  EXPECT_TRUE(state.protective_stop());
  v1::SpeedOverrideRequest nan;
  nan.set_factor(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(dut.controller().SetSpeedOverride(nullptr, &nan, &state).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);

  dut.Close();  // ends the sleep on the clock: the thread is gone, time never moved for it
  EXPECT_EQ(clock.sleepers(), 0U);
  EXPECT_EQ(TruthTime(dut), kUnix0 + 2 * step + skipped);
}

TEST(SimService, CreateRefusesABadRealtimeFactor) {
  prometheus::Registry registry;
  for (const double f : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity()}) {
    const auto dut = SimServiceImpl::Create(Sim(), {.realtime_factor = f}, registry);
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument) << f;
    EXPECT_THAT(dut.status().message(), testing::HasSubstr("realtime_factor")) << f;
  }
}

TEST(SimService, CreateRefusesANullSimulator) {
  prometheus::Registry registry;
  const auto dut = SimServiceImpl::Create(nullptr, {}, registry);
  EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SimService, CreateTakesAValidFactor) {
  prometheus::Registry registry;
  auto dut = SimServiceImpl::Create(Sim(), {.realtime_factor = 2.5}, registry);
  ASSERT_TRUE(dut.ok()) << dut.status();
  (*dut)->Start();
  (*dut)->Close();
}

TEST(SimService, CreateRefusesASupervisorDeadlineOutOfRange) {
  prometheus::Registry registry;
  for (const int64_t d :
       {int64_t{-1}, int64_t{999'999}, SimServiceOptions::kMaxSupervisorDeadlineNs + 1}) {
    const auto dut = SimServiceImpl::Create(Sim(), {.supervisor_deadline_ns = d}, registry);
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument) << d;
    EXPECT_THAT(dut.status().message(), testing::HasSubstr("supervisor_deadline_ns")) << d;
  }
}

TEST(SimService, HoldsTheRobotWithoutItsSupervisorAndResumesOnACommand) {
  util::SimulatedClock clock(0, kUnix0);
  prometheus::Registry registry;
  auto made = SimServiceImpl::Create(Sim(), {.supervisor_deadline_ns = 100'000'000}, registry,
                                     clock);  // realtime factor 1: a step is 10 ms of the clock
  ASSERT_TRUE(made.ok()) << made.status();
  SimServiceImpl& dut = **made;
  dut.Start();
  clock.WaitForSleepers(1);

  // Until the first command: held (scara-table's cycle is commanded, yet nothing moves).
  const v1::ControllerState start = State(dut);
  EXPECT_TRUE(start.supervisor_timeout());
  EXPECT_EQ(start.supervisor_timeout_reason(), "no command from the supervisor yet");
  EXPECT_EQ(start.supervisor_deadline_ns(), 100'000'000);
  EXPECT_EQ(start.last_command_age_ns(), -1);
  EXPECT_FALSE(start.protective_stop());
  Step(clock, 20);
  EXPECT_EQ(Positions(State(dut)), Positions(start));
  EXPECT_EQ(Counter(registry, "ilot_controller_supervisor_timeouts_total"), 0.0);

  // A heartbeat releases it: the cycle runs.
  v1::ControllerState state;
  v1::HeartbeatRequest hb;
  hb.set_sequence(1);
  ASSERT_TRUE(dut.controller().Heartbeat(nullptr, &hb, &state).ok());
  EXPECT_FALSE(state.supervisor_timeout());
  EXPECT_EQ(state.supervisor_timeout_reason(), "");
  EXPECT_EQ(state.last_command_age_ns(), 0);
  // Exactly the deadline later (10 steps of 10 ms): still moving.
  Step(clock, 10);
  const v1::ControllerState at_deadline = State(dut);
  EXPECT_FALSE(at_deadline.supervisor_timeout());
  EXPECT_EQ(at_deadline.last_command_age_ns(), 100'000'000);
  EXPECT_NE(Positions(at_deadline), Positions(start));
  // One step past it: latched before that step, so the robot held where it was.
  Step(clock);
  const v1::ControllerState late = State(dut);
  EXPECT_TRUE(late.supervisor_timeout());
  EXPECT_EQ(late.supervisor_timeout_reason(), "no command for 110.0 ms (deadline 100.0 ms)");
  EXPECT_EQ(Positions(late), Positions(at_deadline));
  EXPECT_EQ(Counter(registry, "ilot_controller_supervisor_timeouts_total"), 1.0);
  Step(clock, 30);
  EXPECT_EQ(Positions(State(dut)), Positions(at_deadline));
  EXPECT_EQ(Counter(registry, "ilot_controller_supervisor_timeouts_total"), 1.0);  // one latch

  // Refused commands refresh nothing: a negative or far-future source time, a NaN override.
  v1::SpeedOverrideRequest o;
  o.set_factor(0.5);
  o.set_source_time_unix_ns(-1);
  grpc::Status st = dut.controller().SetSpeedOverride(nullptr, &o, &state);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), testing::HasSubstr("source_time_unix_ns"));
  const int64_t now_source = kUnix0 + clock.MonotonicNs();  // the time base at factor 1
  o.set_source_time_unix_ns(now_source + SimServiceImpl::kMaxSourceAheadNs + 1);
  st = dut.controller().SetSpeedOverride(nullptr, &o, &state);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), testing::HasSubstr("ahead"));
  EXPECT_TRUE(State(dut).supervisor_timeout());
  EXPECT_EQ(Latency(registry).sample_count, 0U);

  // A command derived from a frame taken 20 ms ago clears the stop; its latency is recorded.
  o.set_source_time_unix_ns(now_source - 20'000'000);
  ASSERT_TRUE(dut.controller().SetSpeedOverride(nullptr, &o, &state).ok());
  EXPECT_FALSE(state.supervisor_timeout());
  EXPECT_EQ(state.speed_override(), 0.5);
  EXPECT_EQ(state.last_command_source_time_unix_ns(), now_source - 20'000'000);
  EXPECT_EQ(state.last_command_receive_time_unix_ns(), now_source);
  const auto latency = Latency(registry);
  EXPECT_EQ(latency.sample_count, 1U);
  EXPECT_DOUBLE_EQ(latency.sample_sum, 0.020);
  // Unknown source time (0): applied, recorded as such, no latency sample.
  v1::JointTrajectory hold;
  auto* w = hold.add_waypoints();
  for (double q : Positions(state)) w->add_q(q);
  w->set_t_s(0.1);
  v1::SetTrajectoryResponse tr;
  ASSERT_TRUE(dut.controller().SetTrajectory(nullptr, &hold, &tr).ok());
  EXPECT_EQ(tr.state().last_command_source_time_unix_ns(), 0);
  EXPECT_EQ(tr.state().last_command_receive_time_unix_ns(), now_source);
  EXPECT_EQ(Latency(registry).sample_count, 1U);
  // The protective stop is separate: engaging it is a command too, and a later timeout keeps it.
  v1::ProtectiveStopRequest stop;
  stop.set_engaged(true);
  Step(clock, 5);
  ASSERT_TRUE(dut.controller().ProtectiveStop(nullptr, &stop, &state).ok());
  EXPECT_EQ(state.last_command_age_ns(), 0);
  Step(clock, 11);
  state = State(dut);
  EXPECT_TRUE(state.supervisor_timeout());
  EXPECT_TRUE(state.protective_stop());
  EXPECT_EQ(Counter(registry, "ilot_controller_supervisor_timeouts_total"), 2.0);
  ASSERT_TRUE(dut.controller().Heartbeat(nullptr, &hb, &state).ok());
  EXPECT_FALSE(state.supervisor_timeout());
  EXPECT_TRUE(state.protective_stop());
  dut.Close();
}

TEST(SimService, WithoutSupervisionTheCycleRunsUncommanded) {
  util::SimulatedClock clock(0, kUnix0);
  prometheus::Registry registry;
  auto made = SimServiceImpl::Create(Sim(), {.supervisor_deadline_ns = 0}, registry, clock);
  ASSERT_TRUE(made.ok()) << made.status();
  SimServiceImpl& dut = **made;
  dut.Start();
  clock.WaitForSleepers(1);
  const v1::ControllerState start = State(dut);
  EXPECT_FALSE(start.supervisor_timeout());
  EXPECT_EQ(start.supervisor_deadline_ns(), 0);
  Step(clock, 20);
  const v1::ControllerState later = State(dut);
  EXPECT_FALSE(later.supervisor_timeout());
  EXPECT_NE(Positions(later), Positions(start));
  EXPECT_EQ(Counter(registry, "ilot_controller_supervisor_timeouts_total"), 0.0);
  dut.Close();
}

// Frames of `sensor` by stamp over the first `seconds` of a fresh simulator, with sensor 0
// silenced over [from_s, from_s + for_s) when for_s > 0; joint states counted apart.
struct Emitted {
  std::vector<int64_t> frames;
  int joint_states = 0;
};
Emitted RunSilenced(double seconds, double from_s, double for_s) {
  auto sim = Sim();
  Emitted e;
  for (double t = 0; t < seconds - 1e-9; t += 0.05) {
    if (for_s > 0 && std::abs(t - from_s) < 1e-9) {
      EXPECT_TRUE(sim->SilenceSensor(0, sim->now_ns() + std::llround(for_s * 1e9)).ok());
    }
    for (const sensors::SensorBundle& b : sim->Step(0.05)) {
      if (b.joints) ++e.joint_states;
      for (const sensors::SensorFrame& f : b.frames) {
        if (f.sensor == 0) e.frames.push_back(f.stamp_ns);
      }
    }
  }
  return e;
}

TEST(CellSimulator, ASilencedSensorEmitsNothingUntilItsTime) {
  const Emitted ref = RunSilenced(1.0, 0, 0), silenced = RunSilenced(1.0, 0.2, 0.5);
  ASSERT_GT(ref.frames.size(), 10U);  // tof_top at 15 Hz
  std::vector<int64_t> want;
  std::copy_if(ref.frames.begin(), ref.frames.end(), std::back_inserter(want),
               [](int64_t ns) { return ns <= 200'000'000 || ns >= 700'000'000; });
  EXPECT_LT(want.size(), ref.frames.size());  // the window held frames
  EXPECT_EQ(silenced.frames, want);           // exactly those are gone, the schedule unchanged
  EXPECT_EQ(silenced.joint_states, ref.joint_states);
  auto sim = Sim();
  EXPECT_EQ(sim->SilenceSensor(1, 1).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(sim->SilenceSensor(-1, 1).code(), absl::StatusCode::kInvalidArgument);
}

TEST(SimService, InjectFaultSilencesANamedSensorAndValidates) {
  util::SimulatedClock clock(0, kUnix0);
  prometheus::Registry registry;
  auto made = SimServiceImpl::Create(Sim(), {}, registry, clock);
  ASSERT_TRUE(made.ok()) << made.status();
  SimServiceImpl& dut = **made;
  dut.Start();
  clock.WaitForSleepers(1);
  Step(clock, 3);
  v1::InjectFaultRequest req;
  v1::InjectFaultResponse resp;
  req.set_sensor("tof_top");
  req.set_silent_for_s(0.5);
  ASSERT_TRUE(dut.InjectFault(nullptr, &req, &resp).ok());
  EXPECT_EQ(resp.silent_until_unix_ns(), kUnix0 + 30'000'000 + 500'000'000);
  req.set_sensor("tof_side");
  grpc::Status st = dut.InjectFault(nullptr, &req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), testing::HasSubstr("'tof_side'"));
  EXPECT_THAT(st.error_message(), testing::HasSubstr("tof_top"));  // what there is
  req.set_sensor("tof_top");
  for (const double s : {-0.1, 3600.5, std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity()}) {
    req.set_silent_for_s(s);
    st = dut.InjectFault(nullptr, &req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s;
    EXPECT_THAT(st.error_message(), testing::HasSubstr("silent_for_s")) << s;
  }
  dut.Close();
}

}  // namespace
}  // namespace ilot::simsvc
