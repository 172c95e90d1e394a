#include "ilot/robot/inverse_kinematics.h"

#include <Eigen/Dense>
#include <random>

#include "absl/strings/str_format.h"

namespace ilot::robot {

Eigen::Vector3d ToolPoint(const RobotModel& robot, const std::vector<double>& q_planning) {
  auto q = robot.FullConfig(q_planning);
  auto X = robot.Forward(q);
  const Eigen::Isometry3d X_0W = robot.X_W0().inverse();
  if (robot.wrist_mode() == WristMode::kFixed) return X_0W * robot.Flange(q).translation();
  return X_0W * (X[static_cast<size_t>(robot.wrist_center_frame())] * robot.wrist_center());
}

absl::StatusOr<std::vector<double>> SolvePositionIk(const RobotModel& robot,
                                                    const Eigen::Vector3d& target_0,
                                                    const std::vector<double>& seed_q,
                                                    const IkOptions& options) {
  const int n = robot.planning_dofs();
  std::mt19937 rng(options.seed);
  double best_err = std::numeric_limits<double>::infinity();
  std::vector<double> best;
  for (int attempt = 0; attempt < options.restarts; ++attempt) {
    std::vector<double> q(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      const Joint& j = robot.joints()[static_cast<size_t>(i)];
      q[static_cast<size_t>(i)] = attempt == 0 && seed_q.size() == static_cast<size_t>(n)
                                      ? std::clamp(seed_q[static_cast<size_t>(i)], j.min, j.max)
                                      : std::uniform_real_distribution<>(j.min, j.max)(rng);
    }
    // Levenberg-Marquardt: shrink the damping after a step that helps, grow it otherwise.
    double lambda = 1e-2;
    Eigen::Vector3d e = target_0 - ToolPoint(robot, q);
    double err = e.norm();
    for (int it = 0; it < options.iterations && err >= options.tolerance_m; ++it) {
      Eigen::MatrixXd J(3, n);
      const Eigen::Vector3d p0 = ToolPoint(robot, q);
      for (int i = 0; i < n; ++i) {
        auto qp = q;
        const double h = 1e-6;
        qp[static_cast<size_t>(i)] += h;
        J.col(i) = (ToolPoint(robot, qp) - p0) / h;
      }
      const Eigen::MatrixXd A = J * J.transpose() + lambda * lambda * Eigen::Matrix3d::Identity();
      const Eigen::VectorXd dq = J.transpose() * A.ldlt().solve(e);
      auto trial = q;
      for (int i = 0; i < n; ++i) {
        const Joint& j = robot.joints()[static_cast<size_t>(i)];
        trial[static_cast<size_t>(i)] = std::clamp(q[static_cast<size_t>(i)] + dq[i], j.min, j.max);
      }
      const Eigen::Vector3d e_trial = target_0 - ToolPoint(robot, trial);
      if (e_trial.norm() < err) {
        q = trial;
        e = e_trial;
        err = e.norm();
        lambda = std::max(1e-6, lambda * 0.5);
      } else {
        lambda = std::min(10.0, lambda * 4);
      }
    }
    if (err < best_err) {
      best_err = err;
      best = q;
    }
    if (err < options.tolerance_m) return q;
  }
  return absl::NotFoundError(
      absl::StrFormat("no configuration of %s reaches (%.3f, %.3f, %.3f) m: best residual %.4f m",
                      robot.name(), target_0.x(), target_0.y(), target_0.z(), best_err));
}

}  // namespace ilot::robot
