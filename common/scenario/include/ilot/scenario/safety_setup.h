// The safety monitor of a scenario's cell: its `safety:` constants, its zones in the robot base
// frame 0, the floor's height there, and one watchdog input per source with a deadline of
// `deadline_periods` periods of that source:
//   sensor:<name>  each scenario sensor, its rate
//   grid, people, cspace, trajectory   one per fused update: the slowest depth / scan sensor
//   joints         the joint-state source, `joint_rate_hz` (or safety.joint_deadline_ms)
//   MonitorSetup s = SafetySetup(scenario, /*joint_rate_hz=*/100);
//   auto m = risk::SafetyMonitor::Create(scenario.robot, scenario.grid, s.config, s.inputs, clock);
#pragma once
#include <cstdint>
#include <vector>

#include "ilot/risk/safety_monitor.h"
#include "ilot/scenario/scenario.h"

namespace ilot::scenario {

struct MonitorSetup {
  risk::MonitorConfig config;
  std::vector<risk::InputSpec> inputs;
  double control_rate_hz = 100.0;
};

/// The cells of `grid` (axis-aligned in frame 0) whose centre lies in a human_only zone of the
/// scenario (its polygon and z range, in W): the keep-out volume the robot never enters
/// (cspace::CSpaceProjection::SetKeepOut). Cells straddling the boundary count when their centre
/// is inside; the robot's own clearance adds the rest.
std::vector<std::uint32_t> KeepOutCells(const Scenario& scenario, const grid::WorkspaceGrid& grid);

/// @pre joint_rate_hz > 0 (the caller's own constant or a validated flag).
MonitorSetup SafetySetup(const Scenario& scenario, double joint_rate_hz);

}  // namespace ilot::scenario
