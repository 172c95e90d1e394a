// Risk metrics of Fischer 2018 at a control point (THESIS-DIGEST.md §7):
//   rho_tot = D_corpsR + D_stop + D_secR + D_secH + D_corpsH
//   K = 0 if D_HR >= rho_tot; 1 if D_HR <= D_corpsH + D_corpsR;
//       else (rho_tot - D_HR) / (rho_tot - D_corpsR - D_corpsH)           (hazardous event)
//   S = Col * De * Lf * (1 + (M_robot V_robot + M_human V_human) * V_convergence)   (severity)
//   P = E * H * (1 + V_robot)                                             (probability)
// D_HR is the distance between the control point and the nearest human cell (centre to centre,
// as in the thesis; D_corpsR is the robot body radius at the point). V_convergence =
// v_robot . u - v_human . u with u the unit vector from the control point to the person: the
// closing speed, positive when they converge; it is taken as 0 when they separate, so S never
// falls below Col * De * Lf. Lf comes from the height of the control point above the floor
// (bands, the head's height is the worst).
#pragma once
#include <Eigen/Core>
#include <vector>

#include "absl/status/status.h"

namespace ilot::risk {

struct FischerParams {
  double d_stop_plus_sec_r_m = 0.15;  ///< D_stop + D_secR
  double d_sec_h_m = 0.85;            ///< D_secH (ISO 13855)
  double d_corps_h_m = 0.0;           ///< D_corpsH (human cells are the body itself)
  double col = 3.0;                   ///< compliant robot with shock detection
  double de = 2.0;                    ///< suction gripper
  double human_mass_kg = 40.0;        ///< effective mass of the body part hit (ISO/TS 15066)
  double e = 2.0;                     ///< clutter, 1..10
  double h = 5.0;                     ///< history, 1..10
  struct LimbBand {
    double max_height_m;  ///< control point heights above the floor up to this
    double factor;
  };
  /// Increasing max_height_m; above the last band the last factor applies.
  std::vector<LimbBand> limb_bands{{0.9, 1.0}, {1.4, 2.0}, {1.6, 3.0}, {2.2, 4.0}};

  [[nodiscard]] absl::Status Validate() const;
};

struct Ksp {
  double k = 0, s = 0, p = 0;
};

/// K for a control point of body radius `d_corps_r_m` at distance `d_hr_m` from the human.
double HazardK(const FischerParams& f, double d_hr_m, double d_corps_r_m);
/// The limb factor at a height above the floor.
double LimbFactor(const FischerParams& f, double height_m);
/// K, S, P at one control point. `u` points from the control point to the person (unit, or zero
/// when there is no person: then K = 0 and V_convergence = 0).
Ksp Evaluate(const FischerParams& f, double d_hr_m, double d_corps_r_m, double height_m,
             double robot_mass_kg, const Eigen::Vector3d& v_robot, const Eigen::Vector3d& v_human,
             const Eigen::Vector3d& u);

}  // namespace ilot::risk
