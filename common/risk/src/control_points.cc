#include "ilot/risk/control_points.h"

namespace ilot::risk {
namespace {

std::vector<Eigen::Vector3d> Positions(const robot::RobotModel& robot, std::span<const double> q) {
  const std::vector<Eigen::Isometry3d> X = robot.Forward(q);
  const Eigen::Isometry3d X_0W = robot.X_W0().inverse();
  std::vector<Eigen::Vector3d> out;
  for (const robot::ControlPoint& c : robot.safety().control_points) {
    out.push_back(X_0W * (X[static_cast<std::size_t>(c.frame)] * c.p));
  }
  return out;
}

}  // namespace

std::vector<ControlPointState> ControlPointStates(const robot::RobotModel& robot,
                                                  std::span<const double> q,
                                                  std::span<const double> qdot) {
  const std::vector<robot::ControlPoint>& cps = robot.safety().control_points;
  const std::vector<Eigen::Vector3d> p = Positions(robot, q);
  std::vector<ControlPointState> out(cps.size());
  for (std::size_t i = 0; i < cps.size(); ++i) {
    out[i].point = &cps[i];
    out[i].p_0 = p[i];
  }
  if (qdot.empty()) return out;
  constexpr double kH = 1e-4;
  std::vector<double> plus(q.begin(), q.end()), minus(q.begin(), q.end());
  for (std::size_t j = 0; j < q.size(); ++j) {
    plus[j] += kH * qdot[j];
    minus[j] -= kH * qdot[j];
  }
  const std::vector<Eigen::Vector3d> pp = Positions(robot, plus), pm = Positions(robot, minus);
  for (std::size_t i = 0; i < cps.size(); ++i) out[i].v_0 = (pp[i] - pm[i]) / (2 * kH);
  return out;
}

}  // namespace ilot::risk
