#include "ilot/scenario/safety_setup.h"

#include <algorithm>
#include <cmath>

namespace ilot::scenario {
namespace {

int64_t Deadline(double periods, double rate_hz) {
  return static_cast<int64_t>(std::ceil(periods / rate_hz * 1e9));
}

risk::ZoneKind Kind(ZoneKind k) {
  switch (k) {
    case ZoneKind::kRobotOnly:
      return risk::ZoneKind::kRobotOnly;
    case ZoneKind::kHumanOnly:
      return risk::ZoneKind::kHumanOnly;
    case ZoneKind::kCollaborative:
      break;
  }
  return risk::ZoneKind::kCollaborative;
}

}  // namespace

std::vector<std::uint32_t> KeepOutCells(const Scenario& sc, const grid::WorkspaceGrid& grid) {
  std::vector<std::uint32_t> out;
  const Eigen::Isometry3d X_W0 = sc.X_W0();
  for (int64_t c = 0; c < grid.Cells(); ++c) {
    const Eigen::Vector3d p_W = X_W0 * grid.Center(c);
    for (const Zone& z : sc.zones) {
      if (z.kind == ZoneKind::kHumanOnly && z.Contains(p_W)) {
        out.push_back(static_cast<std::uint32_t>(c));
        break;
      }
    }
  }
  return out;
}

MonitorSetup SafetySetup(const Scenario& sc, double joint_rate_hz) {
  MonitorSetup out;
  out.config = sc.safety.config;
  out.control_rate_hz = sc.safety.rates.control_rate_hz;
  const double periods = sc.safety.rates.deadline_periods;
  const Eigen::Isometry3d X_0W = sc.X_W0().inverse();
  out.config.floor_z_m = (X_0W * Eigen::Vector3d::Zero()).z();
  out.config.zones.clear();
  for (const Zone& z : sc.zones) {
    risk::MonitorZone mz{z.name, Kind(z.kind), {}};
    for (const Eigen::Vector2d& v : z.polygon_W) {
      mz.polygon_0.push_back((X_0W * Eigen::Vector3d(v.x(), v.y(), 0)).head<2>());
    }
    out.config.zones.push_back(std::move(mz));
  }
  double slowest_fused_hz = 0;
  for (const SensorSpec& s : sc.sensors) {
    out.inputs.push_back({"sensor:" + s.name, Deadline(periods, s.rate_hz)});
    if (s.kind != sensors::SensorKind::kRgb) {
      slowest_fused_hz = slowest_fused_hz == 0 ? s.rate_hz : std::min(slowest_fused_hz, s.rate_hz);
    }
  }
  if (slowest_fused_hz > 0) {
    for (const char* name : {"grid", "people", "cspace", "trajectory"}) {
      out.inputs.push_back({name, Deadline(periods, slowest_fused_hz)});
    }
  }
  const double joint_ms = sc.safety.rates.joint_deadline_ms;
  out.inputs.push_back({"joints", joint_ms > 0 ? static_cast<int64_t>(joint_ms * 1e6)
                                               : Deadline(periods, joint_rate_hz)});
  return out;
}

}  // namespace ilot::scenario
