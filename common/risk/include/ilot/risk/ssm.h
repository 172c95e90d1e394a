// ISO/TS 15066 speed and separation monitoring (clause 5.5.4; notes in ../shared/notes/ssm.md):
// the protective separation distance
//   S_p = S_h + S_r + S_s + C + Z_d + Z_r,  S_h = v_h (T_r + T_s),  S_r = v_r T_r,
//   S_s = the robot's stopping distance from v_r (constant deceleration, or the maker's table,
//         whichever is longer),
// and its inverse: the largest robot speed v_r that keeps the current separation S >= S_p.
//   SsmParams p;  Stopping stop{.deceleration_mps2 = 2.5};
//   double v = AllowedSpeed(p, stop, /*separation_m=*/1.5, /*v_h=*/1.6);   // m/s, 0 = stop
// Units: m, s, m/s. Pure functions, no state.
#pragma once
#include <vector>

#include "ilot/robot/robot_model.h"

namespace ilot::risk {

struct SsmParams {
  double reaction_time_s = 0.1;  ///< T_r: sensor age + processing + command latency (measured)
  /// T_s in S_h. > 0: this fixed value (the closed form of ssm.md); 0: the stopping time at
  /// the robot speed being checked (from Stopping), found by bisection.
  double stopping_time_s = 0.0;
  double intrusion_m = 0.10;          ///< C (ISO 13855: a 3-D grid that sees arms, ~2 cells)
  double human_uncertainty_m = 0.05;  ///< Z_d: cell size, sensor noise, tracking lag
  double robot_uncertainty_m = 0.02;  ///< Z_r: encoders, model
  /// v_h when the person's speed is not measured (ISO 13855: 1.6 walking, 2.0 hands and arms).
  double default_human_speed_mps = 1.6;
  /// true: a tracked person's measured speed replaces the default when it is larger; the
  /// default stays a floor (a standing person may start walking).
  bool measured_human_speed = true;
  /// true: speeds along the human-robot direction (the standard's form); false: full speed
  /// magnitudes (conservative, the default).
  bool directional = false;

  /// InvalidArgument naming the field for a negative or non-finite value.
  [[nodiscard]] absl::Status Validate() const;
};

/// The robot's stopping behaviour at a control point.
struct Stopping {
  double deceleration_mps2 = 2.5;
  std::vector<robot::StopSample> table;  ///< maker's data, increasing speed (may be empty)

  static Stopping FromRobot(const robot::SafetyData& safety);
  /// Stopping distance from speed v (the longer of v^2 / 2a and the table, linear in between,
  /// extrapolated with the last sample's distance / v^2 ratio).
  [[nodiscard]] double Distance(double v_mps) const;
  /// Stopping time from speed v (the longer of v / a and the table).
  [[nodiscard]] double Time(double v_mps) const;
};

/// S_p for a person moving at v_h and the robot at v_r (both >= 0), m.
double ProtectiveSeparation(const SsmParams& p, const Stopping& stop, double v_h_mps,
                            double v_r_mps);

/// The largest v_r in [0, v_max] with ProtectiveSeparation(v_h, v_r) <= separation_m; 0 when
/// even v_r = 0 violates it (protective stop). Closed form with a fixed T_s and no table
/// (v_r = a (-T_r + sqrt(T_r^2 + 2 D' / a)), D' = S - v_h (T_r + T_s) - C - Z_d - Z_r), else
/// bisection (S_p grows with v_r). +inf separation gives v_max.
double AllowedSpeed(const SsmParams& p, const Stopping& stop, double separation_m, double v_h_mps,
                    double v_max_mps = 10.0);

/// D' of ssm.md at v_r = 0: the separation left once the person's approach during reaction and
/// stop and the constant terms are taken off; <= 0 means protective stop.
double SeparationMargin(const SsmParams& p, const Stopping& stop, double separation_m,
                        double v_h_mps);

/// min(1, allowed / planned) in [0, 1]; 1 when the robot is not planned to move.
double SpeedRatio(double allowed_mps, double planned_mps);

}  // namespace ilot::risk
