// SimServiceImpl on a simulated clock: the stepping thread sleeps on the injected clock, steps
// exactly when the clock reaches each step's due time (kStepNs / realtime factor), stamps on the
// clock's unix time, drops the debt when more than a second behind, and stops on Close; the
// controller service answers from the same simulator.
#include "sim_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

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

double Overruns(prometheus::Registry& registry) {
  for (const auto& family : registry.Collect()) {
    if (family.name == "ilot_sim_overruns_total") return family.metric.at(0).counter.value;
  }
  ADD_FAILURE() << "no ilot_sim_overruns_total";
  return -1;
}

TEST(SimService, StepsExactlyWhenTheInjectedClockSays) {
  util::SimulatedClock clock(0, kUnix0);
  prometheus::Registry registry;
  auto made = SimServiceImpl::Create(Sim(), 2.0, registry, clock);  // 2 simulated s per clock s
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

  // Two seconds behind: one step, the debt dropped (counted), pacing restarts from now.
  EXPECT_EQ(Overruns(registry), 0.0);
  clock.AdvanceNs(2'000'000'000);
  clock.WaitForSleepers(1);
  EXPECT_EQ(TruthTime(dut), kUnix0 + 2 * step);
  EXPECT_EQ(Overruns(registry), 1.0);
  // The late step is the new origin, so the next one is due two steps (of the clock) from now.
  EXPECT_EQ(clock.NextDeadlineNs(), clock.MonotonicNs() + 2 * (step / 2));

  // The controller answers from the same simulator, on the same time base.
  v1::ControllerState state;
  ASSERT_TRUE(dut.controller().GetState(nullptr, nullptr, &state).ok());
  EXPECT_EQ(state.source_time_unix_ns(), kUnix0 + 2 * step);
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
  EXPECT_EQ(TruthTime(dut), kUnix0 + 2 * step);
}

TEST(SimService, CreateRefusesABadRealtimeFactor) {
  prometheus::Registry registry;
  for (const double f : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity()}) {
    const auto dut = SimServiceImpl::Create(Sim(), f, registry);
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument) << f;
    EXPECT_THAT(dut.status().message(), testing::HasSubstr("realtime_factor")) << f;
  }
}

TEST(SimService, CreateRefusesANullSimulator) {
  prometheus::Registry registry;
  const auto dut = SimServiceImpl::Create(nullptr, 1.0, registry);
  EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SimService, CreateTakesAValidFactor) {
  prometheus::Registry registry;
  auto dut = SimServiceImpl::Create(Sim(), 2.5, registry);
  ASSERT_TRUE(dut.ok()) << dut.status();
  (*dut)->Start();
  (*dut)->Close();
}

}  // namespace
}  // namespace ilot::simsvc
