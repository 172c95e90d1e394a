#include "ilot/scenario/safety_setup.h"

#include <gtest/gtest.h>

#include <algorithm>

namespace ilot::scenario {
namespace {

TEST(SafetySetup, InputsAtThreePeriodsOfTheirSource) {
  auto sc = Scenario::Load("scenarios/baxter-table.yaml");
  ASSERT_TRUE(sc.ok()) << sc.status();
  const MonitorSetup s = SafetySetup(*sc, 100.0);
  auto find = [&](const std::string& name) {
    return std::find_if(s.inputs.begin(), s.inputs.end(),
                        [&](const risk::InputSpec& i) { return i.name == name; });
  };
  ASSERT_NE(find("joints"), s.inputs.end());
  EXPECT_EQ(find("joints")->deadline_ns, 150'000'000);  // its safety.joint_deadline_ms
  sc->safety.rates.joint_deadline_ms = 0;
  const MonitorSetup periods = SafetySetup(*sc, 100.0);
  EXPECT_EQ(periods.inputs.back().name, "joints");
  EXPECT_EQ(periods.inputs.back().deadline_ns, 30'000'000);  // 3 periods at 100 Hz
  double slowest = 1e9;
  for (const SensorSpec& spec : sc->sensors) {
    auto it = find("sensor:" + spec.name);
    ASSERT_NE(it, s.inputs.end()) << spec.name;
    EXPECT_NEAR(static_cast<double>(it->deadline_ns), 3e9 / spec.rate_hz, 1.0);
    if (spec.kind != sensors::SensorKind::kRgb) slowest = std::min(slowest, spec.rate_hz);
  }
  for (const char* name : {"grid", "people", "cspace", "trajectory"}) {
    ASSERT_NE(find(name), s.inputs.end()) << name;
    EXPECT_NEAR(static_cast<double>(find(name)->deadline_ns), 3e9 / slowest, 1.0);
  }
  // Every zone, in frame 0: the robot-only zone holds the robot's base.
  ASSERT_EQ(s.config.zones.size(), sc->zones.size());
  const Eigen::Vector3d base_W = sc->X_W0() * Eigen::Vector3d::Zero();
  const Eigen::Vector3d base_0 = sc->X_W0().inverse() * base_W;
  bool base_in_robot_only = false;
  for (const risk::MonitorZone& z : s.config.zones) {
    base_in_robot_only |=
        z.kind == risk::ZoneKind::kRobotOnly && risk::InPolygon(z.polygon_0, base_0.head<2>());
  }
  EXPECT_TRUE(base_in_robot_only);
  EXPECT_NEAR(s.config.floor_z_m, -(sc->X_W0() * Eigen::Vector3d::Zero()).z(), 1e-12);
}

TEST(SafetySetup, KeepOutCellsAreTheHumanOnlyZonesCells) {
  auto sc = Scenario::Load("scenarios/scara-table.yaml");
  ASSERT_TRUE(sc.ok()) << sc.status();
  const std::vector<std::uint32_t> cells = KeepOutCells(*sc, sc->grid);
  ASSERT_FALSE(cells.empty());
  std::vector<uint8_t> in(static_cast<std::size_t>(sc->grid.Cells()), 0);
  for (std::uint32_t c : cells) in[c] = 1;
  const int aisle = sc->FindZone("aisle");
  ASSERT_GE(aisle, 0);
  for (int64_t c = 0; c < sc->grid.Cells(); ++c) {
    const Eigen::Vector3d p_W = sc->X_W0() * sc->grid.Center(c);
    ASSERT_EQ(in[static_cast<std::size_t>(c)] != 0,
              sc->zones[static_cast<std::size_t>(aisle)].Contains(p_W))
        << c;
  }
}

}  // namespace
}  // namespace ilot::scenario
