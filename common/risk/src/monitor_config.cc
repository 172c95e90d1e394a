#include "ilot/risk/monitor_config.h"

#include "ilot/util/status_macros.h"

namespace ilot::risk {
namespace {

using util::YamlReader;

absl::StatusOr<double> NonNegative(const YamlReader& rd, const YAML::Node& n, const char* key,
                                   const std::string& field, double fallback) {
  double v = 0;
  ILOT_ASSIGN_OR_RETURN(v, rd.Number(n, key, field, fallback));
  if (v < 0) {
    return rd.Error(YamlReader::Child(n, key), field + "." + key, "must be >= 0");
  }
  return v;
}

}  // namespace

absl::StatusOr<MonitorSection> ReadMonitorSection(const YamlReader& rd, const YAML::Node& node,
                                                  const std::string& field) {
  MonitorSection out;
  if (!node.IsDefined()) return out;
  ILOT_RETURN_IF_ERROR(
      rd.Keys(node, field,
              {"ssm", "fischer", "person_radius_m", "reset_required", "release_hold_s",
               "deadline_periods", "control_rate_hz", "joint_deadline_ms"}));
  MonitorConfig& c = out.config;
  if (const YAML::Node s = YamlReader::Child(node, "ssm"); s.IsDefined()) {
    const std::string f = field + ".ssm";
    ILOT_RETURN_IF_ERROR(
        rd.Keys(s, f,
                {"reaction_time_s", "stopping_time_s", "intrusion_m", "human_uncertainty_m",
                 "robot_uncertainty_m", "human_speed_mps", "measured_human_speed", "directional"}));
    SsmParams& p = c.ssm;
    ILOT_ASSIGN_OR_RETURN(p.reaction_time_s,
                          NonNegative(rd, s, "reaction_time_s", f, p.reaction_time_s));
    ILOT_ASSIGN_OR_RETURN(p.stopping_time_s,
                          NonNegative(rd, s, "stopping_time_s", f, p.stopping_time_s));
    ILOT_ASSIGN_OR_RETURN(p.intrusion_m, NonNegative(rd, s, "intrusion_m", f, p.intrusion_m));
    ILOT_ASSIGN_OR_RETURN(p.human_uncertainty_m,
                          NonNegative(rd, s, "human_uncertainty_m", f, p.human_uncertainty_m));
    ILOT_ASSIGN_OR_RETURN(p.robot_uncertainty_m,
                          NonNegative(rd, s, "robot_uncertainty_m", f, p.robot_uncertainty_m));
    ILOT_ASSIGN_OR_RETURN(p.default_human_speed_mps,
                          rd.Positive(s, "human_speed_mps", f, p.default_human_speed_mps));
    ILOT_ASSIGN_OR_RETURN(p.measured_human_speed,
                          rd.Bool(s, "measured_human_speed", f, p.measured_human_speed));
    ILOT_ASSIGN_OR_RETURN(p.directional, rd.Bool(s, "directional", f, p.directional));
  }
  if (const YAML::Node s = YamlReader::Child(node, "fischer"); s.IsDefined()) {
    const std::string f = field + ".fischer";
    ILOT_RETURN_IF_ERROR(rd.Keys(
        s, f, {"d_sec_h_m", "d_stop_plus_sec_r_m", "col", "de", "e", "h", "human_mass_kg"}));
    FischerParams& p = c.fischer;
    ILOT_ASSIGN_OR_RETURN(p.d_sec_h_m, NonNegative(rd, s, "d_sec_h_m", f, p.d_sec_h_m));
    ILOT_ASSIGN_OR_RETURN(p.d_stop_plus_sec_r_m,
                          NonNegative(rd, s, "d_stop_plus_sec_r_m", f, p.d_stop_plus_sec_r_m));
    ILOT_ASSIGN_OR_RETURN(p.col, rd.Positive(s, "col", f, p.col));
    ILOT_ASSIGN_OR_RETURN(p.de, rd.Positive(s, "de", f, p.de));
    ILOT_ASSIGN_OR_RETURN(p.e, rd.Positive(s, "e", f, p.e));
    ILOT_ASSIGN_OR_RETURN(p.h, rd.Positive(s, "h", f, p.h));
    ILOT_ASSIGN_OR_RETURN(p.human_mass_kg, rd.Positive(s, "human_mass_kg", f, p.human_mass_kg));
  }
  ILOT_ASSIGN_OR_RETURN(c.person_radius_m,
                        NonNegative(rd, node, "person_radius_m", field, c.person_radius_m));
  ILOT_ASSIGN_OR_RETURN(c.reset_required, rd.Bool(node, "reset_required", field, c.reset_required));
  ILOT_ASSIGN_OR_RETURN(c.release_hold_s,
                        NonNegative(rd, node, "release_hold_s", field, c.release_hold_s));
  MonitorRates& r = out.rates;
  ILOT_ASSIGN_OR_RETURN(r.deadline_periods,
                        rd.Number(node, "deadline_periods", field, r.deadline_periods));
  if (r.deadline_periods <= 1 || r.deadline_periods > 100) {
    return rd.Error(node["deadline_periods"], field + ".deadline_periods", "must be in (1, 100]");
  }
  ILOT_ASSIGN_OR_RETURN(r.control_rate_hz,
                        rd.Number(node, "control_rate_hz", field, r.control_rate_hz));
  if (r.control_rate_hz < 10 || r.control_rate_hz > 1000) {
    return rd.Error(node["control_rate_hz"], field + ".control_rate_hz", "must be in [10, 1000]");
  }
  ILOT_ASSIGN_OR_RETURN(r.joint_deadline_ms,
                        NonNegative(rd, node, "joint_deadline_ms", field, r.joint_deadline_ms));
  if (r.joint_deadline_ms > 10'000) {
    return rd.Error(node["joint_deadline_ms"], field + ".joint_deadline_ms",
                    "must be at most 10000");
  }
  ILOT_RETURN_IF_ERROR(c.Validate());
  return out;
}

}  // namespace ilot::risk
