#include "ilot/risk/fischer.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace ilot::risk {

absl::Status FischerParams::Validate() const {
  for (const auto& [v, f] : {std::pair{d_stop_plus_sec_r_m, "d_stop_plus_sec_r_m"},
                             {d_sec_h_m, "d_sec_h_m"},
                             {d_corps_h_m, "d_corps_h_m"},
                             {col, "col"},
                             {de, "de"},
                             {human_mass_kg, "human_mass_kg"},
                             {e, "e"},
                             {h, "h"}}) {
    if (!std::isfinite(v) || v < 0) {
      return absl::InvalidArgumentError(absl::StrCat(f, ": must be finite and >= 0, got ", v));
    }
  }
  if (limb_bands.empty()) return absl::InvalidArgumentError("limb_bands: at least one band");
  for (std::size_t i = 0; i < limb_bands.size(); ++i) {
    const LimbBand& b = limb_bands[i];
    if (!std::isfinite(b.max_height_m) || !std::isfinite(b.factor) || b.factor <= 0 ||
        (i > 0 && b.max_height_m <= limb_bands[i - 1].max_height_m)) {
      return absl::InvalidArgumentError(
          absl::StrCat("limb_bands[", i, "]: heights must increase and factors be finite and > 0"));
    }
  }
  return absl::OkStatus();
}

double HazardK(const FischerParams& f, double d_hr, double d_corps_r) {
  const double rho_tot = d_corps_r + f.d_stop_plus_sec_r_m + f.d_sec_h_m + f.d_corps_h_m;
  if (d_hr >= rho_tot) return 0.0;
  const double contact = f.d_corps_h_m + d_corps_r;
  if (d_hr <= contact) return 1.0;
  return (rho_tot - d_hr) / (rho_tot - contact);
}

double LimbFactor(const FischerParams& f, double height_m) {
  for (const FischerParams::LimbBand& b : f.limb_bands) {
    if (height_m <= b.max_height_m) return b.factor;
  }
  return f.limb_bands.back().factor;
}

Ksp Evaluate(const FischerParams& f, double d_hr, double d_corps_r, double height_m,
             double robot_mass_kg, const Eigen::Vector3d& v_robot, const Eigen::Vector3d& v_human,
             const Eigen::Vector3d& u) {
  Ksp out;
  const bool person = u.squaredNorm() > 0;
  out.k = person ? HazardK(f, d_hr, d_corps_r) : 0.0;
  const double converge = person ? std::max(0.0, v_robot.dot(u) - v_human.dot(u)) : 0.0;
  out.s = f.col * f.de * LimbFactor(f, height_m) *
          (1.0 + (robot_mass_kg * v_robot.norm() + f.human_mass_kg * v_human.norm()) * converge);
  out.p = f.e * f.h * (1.0 + v_robot.norm());
  return out;
}

}  // namespace ilot::risk
