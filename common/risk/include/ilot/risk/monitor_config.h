// The scenario's `safety:` block (scenarios/README.md): every constant of the safety monitor,
// per cell. Unknown keys and values out of range are errors naming file:line:column and field.
//   safety:
//     ssm: {reaction_time_s: 0.1, stopping_time_s: 0, intrusion_m: 0.10,
//           human_uncertainty_m: 0.05, robot_uncertainty_m: 0.02, human_speed_mps: 1.6,
//           measured_human_speed: true, directional: false}
//     fischer: {d_sec_h_m: 0.85, d_stop_plus_sec_r_m: 0.15, col: 3, de: 2, e: 2, h: 5,
//               human_mass_kg: 40}
//     person_radius_m: 0.25
//     reset_required: false
//     release_hold_s: 0.2
//     deadline_periods: 3      # watchdog deadline of every input, in periods of its source
//     control_rate_hz: 100     # decisions per second
//     joint_deadline_ms: 0     # > 0: the joint states' deadline instead of deadline_periods
//                              # control periods (a simulator renders between joint samples)
#pragma once
#include <string>

#include "absl/status/statusor.h"
#include "ilot/risk/safety_monitor.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::risk {

/// How the monitor is run, beside its policy.
struct MonitorRates {
  double deadline_periods = 3.0;   ///< > 1
  double control_rate_hz = 100.0;  ///< 10..1000
  double joint_deadline_ms = 0.0;  ///< > 0: replaces deadline_periods for the joint states
};

struct MonitorSection {
  MonitorConfig config;
  MonitorRates rates;
};

/// Reads `node` (the `safety:` map; an undefined node gives the defaults).
absl::StatusOr<MonitorSection> ReadMonitorSection(const util::YamlReader& rd,
                                                  const YAML::Node& node, const std::string& field);

}  // namespace ilot::risk
