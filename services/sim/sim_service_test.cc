// SimServiceImpl::Create enforces what the adapter needs: a simulator and a usable realtime factor.
#include "sim_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>

namespace ilot::simsvc {
namespace {

std::unique_ptr<scenario::CellSimulator> Sim() {
  auto sc = scenario::Scenario::Load("scenarios/scara-table.yaml");
  EXPECT_TRUE(sc.ok()) << sc.status();
  auto sim = scenario::CellSimulator::Create(*sc);
  EXPECT_TRUE(sim.ok()) << sim.status();
  return sim.ok() ? *std::move(sim) : nullptr;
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
