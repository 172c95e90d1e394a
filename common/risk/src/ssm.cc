#include "ilot/risk/ssm.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace ilot::risk {
namespace {

absl::Status NonNegative(double v, const char* field) {
  if (!std::isfinite(v) || v < 0) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": must be finite and >= 0, got ", v));
  }
  return absl::OkStatus();
}

// Linear interpolation of the table's `member` at v, extrapolated quadratically past the last
// sample (distance) or linearly (time) from the origin through the last sample.
template <typename Get>
double Table(const std::vector<robot::StopSample>& t, double v, Get get, bool quadratic) {
  if (t.empty() || v <= 0) return 0.0;
  if (v >= t.back().speed_mps) {
    const double r = v / t.back().speed_mps;
    return get(t.back()) * (quadratic ? r * r : r);
  }
  double v0 = 0, y0 = 0;
  for (const robot::StopSample& s : t) {
    if (v <= s.speed_mps) return y0 + (get(s) - y0) * (v - v0) / (s.speed_mps - v0);
    v0 = s.speed_mps;
    y0 = get(s);
  }
  return y0;
}

}  // namespace

absl::Status SsmParams::Validate() const {
  for (const auto& [v, f] : {std::pair{reaction_time_s, "reaction_time_s"},
                             {stopping_time_s, "stopping_time_s"},
                             {intrusion_m, "intrusion_m"},
                             {human_uncertainty_m, "human_uncertainty_m"},
                             {robot_uncertainty_m, "robot_uncertainty_m"},
                             {default_human_speed_mps, "default_human_speed_mps"}}) {
    if (absl::Status st = NonNegative(v, f); !st.ok()) return st;
  }
  return absl::OkStatus();
}

Stopping Stopping::FromRobot(const robot::SafetyData& safety) {
  return Stopping{.deceleration_mps2 = safety.deceleration_mps2, .table = safety.stopping_table};
}

double Stopping::Distance(double v) const {
  if (v <= 0) return 0.0;
  const double constant = v * v / (2.0 * deceleration_mps2);
  return std::max(constant,
                  Table(
                      table, v, [](const robot::StopSample& s) { return s.distance_m; }, true));
}

double Stopping::Time(double v) const {
  if (v <= 0) return 0.0;
  return std::max(v / deceleration_mps2,
                  Table(
                      table, v, [](const robot::StopSample& s) { return s.time_s; }, false));
}

double ProtectiveSeparation(const SsmParams& p, const Stopping& stop, double v_h, double v_r) {
  const double t_s = p.stopping_time_s > 0 ? p.stopping_time_s : stop.Time(v_r);
  return v_h * (p.reaction_time_s + t_s) + v_r * p.reaction_time_s + stop.Distance(v_r) +
         p.intrusion_m + p.human_uncertainty_m + p.robot_uncertainty_m;
}

double SeparationMargin(const SsmParams& p, const Stopping& stop, double separation_m, double v_h) {
  return separation_m - ProtectiveSeparation(p, stop, v_h, 0.0);
}

double AllowedSpeed(const SsmParams& p, const Stopping& stop, double separation_m, double v_h,
                    double v_max) {
  if (std::isinf(separation_m) && separation_m > 0) return v_max;
  if (!(SeparationMargin(p, stop, separation_m, v_h) > 0)) return 0.0;
  if (p.stopping_time_s > 0 && stop.table.empty()) {
    const double a = stop.deceleration_mps2, tr = p.reaction_time_s;
    const double d = separation_m - v_h * (tr + p.stopping_time_s) - p.intrusion_m -
                     p.human_uncertainty_m - p.robot_uncertainty_m;
    return std::min(v_max, a * (-tr + std::sqrt(tr * tr + 2.0 * d / a)));
  }
  if (ProtectiveSeparation(p, stop, v_h, v_max) <= separation_m) return v_max;
  double lo = 0.0, hi = v_max;  // S_p(lo) <= S < S_p(hi)
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ProtectiveSeparation(p, stop, v_h, mid) <= separation_m ? lo : hi) = mid;
  }
  return lo;
}

double SpeedRatio(double allowed, double planned) {
  if (!(planned > 1e-9)) return 1.0;
  return std::clamp(allowed / planned, 0.0, 1.0);
}

}  // namespace ilot::risk
