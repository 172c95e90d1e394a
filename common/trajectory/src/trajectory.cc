#include "ilot/trajectory/trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "ilot/util/check.h"

namespace ilot::trajectory {
Eigen::VectorXd Diff(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                     const std::vector<double>& period) {
  Eigen::VectorXd d = b - a;
  for (size_t i = 0; i < period.size() && i < static_cast<size_t>(d.size()); ++i) {
    const double p = period[i];
    if (p > 0.0) d[i] -= p * std::round(d[i] / p);
  }
  return d;
}

namespace {

absl::Status CheckPeriod(const std::vector<double>& period, Eigen::Index n) {
  if (!period.empty() && static_cast<Eigen::Index>(period.size()) != n) {
    return absl::InvalidArgumentError("period must be empty or one entry per joint");
  }
  return absl::OkStatus();
}

}  // namespace

double FusionWeight(int k, int horizon, double gamma, double distance) {
  const double b = static_cast<double>(k) / horizon + 1.0 - std::tanh(gamma * distance);
  return std::clamp(b, 0.0, 1.0);
}

absl::StatusOr<Path> FuseTrajectories(const Path& current, const Path& fresh,
                                      const DistanceFn& distance, const FusionParams& params) {
  if (fresh.empty()) return absl::InvalidArgumentError("the new trajectory is empty");
  if (params.horizon < 1) return absl::InvalidArgumentError("horizon K must be >= 1");
  if (!(params.gamma >= 0.0)) return absl::InvalidArgumentError("gamma must be >= 0");
  const Eigen::Index n = fresh.front().size();
  if (auto st = CheckPeriod(params.period, n); !st.ok()) return st;
  for (const auto* p : {&current, &fresh}) {
    for (const Eigen::VectorXd& q : *p) {
      if (q.size() != n) return absl::InvalidArgumentError("joint count mismatch");
    }
  }
  Path out;
  out.reserve(fresh.size());
  for (size_t k = 0; k < fresh.size(); ++k) {
    if (k >= current.size()) {
      out.push_back(fresh[k]);
      continue;
    }
    const double beta =
        FusionWeight(static_cast<int>(k), params.horizon, params.gamma, distance(current[k]));
    out.push_back(current[k] + beta * Diff(current[k], fresh[k], params.period));
  }
  return out;
}

Eigen::VectorXd MaxJointSpeed(double distance, int joints, const SpeedParams& params) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(joints);
  if (!(distance >= params.d_secu) || !(distance > 0.0)) return v;
  const double base = params.lambda * std::sqrt(distance);
  for (int i = 0; i < joints; ++i) {
    v[i] = base;
    if (static_cast<size_t>(i) < params.collaborative_max.size()) {
      v[i] = std::min(v[i], params.collaborative_max[i]);
    }
  }
  return v;
}

namespace parametrize {

absl::Status CheckInputs(const Path& path, const JointLimits& limits, const SpeedParams& speed,
                         const std::vector<double>& period) {
  if (path.empty()) return absl::InvalidArgumentError("empty path");
  const Eigen::Index n = path.front().size();
  if (limits.max_velocity.size() != n || limits.max_acceleration.size() != n) {
    return absl::InvalidArgumentError("limits need one entry per joint");
  }
  if ((limits.max_velocity.array() <= 0.0).any() ||
      (limits.max_acceleration.array() <= 0.0).any()) {
    return absl::InvalidArgumentError("limits must be > 0");
  }
  if (!(speed.lambda > 0.0) || speed.d_secu < 0.0) {
    return absl::InvalidArgumentError("lambda must be > 0 and d_secu >= 0");
  }
  if (auto st = CheckPeriod(period, n); !st.ok()) return st;
  for (const Eigen::VectorXd& q : path) {
    if (q.size() != n) return absl::InvalidArgumentError("joint count mismatch");
  }
  return absl::OkStatus();
}

KeptPoints KeepPoints(const Path& path, const DistanceFn& distance, const JointLimits& limits,
                      const SpeedParams& speed, const std::vector<double>& period) {
  // The part of CheckInputs whose violation would read out of bounds here (the rest only makes
  // the timing meaningless); Parametrize runs the whole check once before.
  ILOT_CHECK(!path.empty() && limits.max_velocity.size() == path.front().size() &&
                 limits.max_acceleration.size() == path.front().size() &&
                 (period.empty() || period.size() == static_cast<size_t>(path.front().size())),
             "trajectory::parametrize::KeepPoints: inputs that CheckInputs refuses");
  KeptPoints out;
  const int nj = static_cast<int>(path.front().size());
  for (size_t k = 0; k < path.size(); ++k) {
    if (!out.q.empty() && Diff(out.q.back(), path[k], period).cwiseAbs().maxCoeff() == 0.0)
      continue;
    const double d = distance(path[k]);
    const bool too_close = !(d >= speed.d_secu) || !(d > 0.0);
    if (!out.q.empty() && too_close) {
      out.stopped_early = true;
      break;
    }
    out.q.push_back(path[k]);
    out.cap.push_back(MaxJointSpeed(d, nj, speed).cwiseMin(limits.max_velocity));
    if (out.q.size() == 1 && too_close) {
      out.stopped_early = k + 1 < path.size();
      break;
    }
  }
  return out;
}

std::vector<double> RateBounds(const std::vector<Eigen::VectorXd>& delta,
                               const std::vector<Eigen::VectorXd>& cap,
                               const Eigen::VectorXd& max_acceleration) {
  const Eigen::VectorXd& a = max_acceleration;
  const size_t m = delta.size() + 1;
  const int nj = static_cast<int>(a.size());
  const double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> r(m - 1, kInf);
  for (size_t j = 0; j + 1 < m; ++j) {
    for (int i = 0; i < nj; ++i) {
      const double dq = std::abs(delta[j][i]);
      if (dq == 0.0) continue;
      const double v = std::min(cap[j][i], cap[j + 1][i]);
      r[j] = std::min(r[j], v / dq);
      if (j == 0 || j + 2 == m) r[j] = std::min(r[j], std::sqrt(a[i] / (2.0 * dq)));
    }
  }
  for (size_t j = 1; j + 1 < m; ++j) {
    for (int i = 0; i < nj; ++i) {
      const double turn = std::abs(delta[j][i] - delta[j - 1][i]);
      if (turn == 0.0) continue;
      const double rc = std::sqrt(a[i] / turn);
      r[j - 1] = std::min(r[j - 1], rc);
      r[j] = std::min(r[j], rc);
    }
  }
  for (double& x : r) {
    if (!(x > 0.0)) x = 0.0;
  }
  return r;
}

bool RatesRespectAcceleration(const std::vector<Eigen::VectorXd>& delta,
                              const Eigen::VectorXd& max_acceleration, size_t j, double r_prev,
                              double r_next) {
  const double room = 0.5 * (1.0 / r_prev + 1.0 / r_next);
  for (int i = 0; i < max_acceleration.size(); ++i) {
    const double dv = delta[j][i] * r_next - delta[j - 1][i] * r_prev;
    if (std::abs(dv) > max_acceleration[i] * room * (1.0 - 1e-12)) return false;
  }
  return true;
}

bool ShapeRates(const std::vector<Eigen::VectorXd>& delta, const Eigen::VectorXd& max_acceleration,
                std::vector<double>& r) {
  const size_t m = delta.size() + 1;
  auto ok_rates = [&](size_t j, double r_prev, double r_next) {
    return RatesRespectAcceleration(delta, max_acceleration, j, r_prev, r_next);
  };
  // Largest x in [lo, hi] such that pred holds on [lo, x], with pred(lo) true (equal rates on
  // both sides of a waypoint are feasible once the corner bound holds). Keeping to the interval
  // that contains lo avoids the degenerate slow/fast alternation the discrete model would allow.
  auto largest = [](double lo, double hi, auto&& pred) {
    if (pred(hi)) return hi;
    for (int it = 0; it < 50; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (pred(mid)) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    return lo;
  };
  // Backward: decelerate ahead of slow segments, over as many segments as it takes.
  for (size_t j = m - 2; j >= 1; --j) {
    if (r[j - 1] > r[j] && r[j] > 0.0)
      r[j - 1] = largest(r[j], r[j - 1], [&](double x) { return ok_rates(j, x, r[j]); });
  }
  // Forward: accelerate only as fast as allowed.
  for (size_t j = 1; j + 1 < m; ++j) {
    if (r[j] > r[j - 1] && r[j - 1] > 0.0)
      r[j] = largest(r[j - 1], r[j], [&](double x) { return ok_rates(j, r[j - 1], x); });
  }
  bool feasible = true;
  for (size_t j = 0; j + 1 < m; ++j) feasible = feasible && r[j] > 0.0 && std::isfinite(r[j]);
  for (size_t j = 1; feasible && j + 1 < m; ++j) feasible = ok_rates(j, r[j - 1], r[j]);
  return feasible;
}

std::vector<double> FallbackDurations(const std::vector<Eigen::VectorXd>& delta,
                                      const std::vector<Eigen::VectorXd>& cap,
                                      const Eigen::VectorXd& max_acceleration) {
  const Eigen::VectorXd& a = max_acceleration;
  const size_t m = delta.size() + 1;
  const int nj = static_cast<int>(a.size());
  std::vector<double> dt(m - 1, 0.0);
  for (size_t j = 0; j + 1 < m; ++j) {
    for (int i = 0; i < nj; ++i) {
      const double v = std::min(cap[j][i], cap[j + 1][i]);
      const double dq = std::abs(delta[j][i]);
      if (dq == 0.0) continue;
      dt[j] = std::max(dt[j], v > 0.0 ? dq / v : std::numeric_limits<double>::infinity());
      if (j == 0 || j + 2 == m) dt[j] = std::max(dt[j], std::sqrt(2.0 * dq / a[i]));
    }
  }
  // Acceleration at interior waypoint j (between segments j-1 and j).
  auto ok_at = [&](size_t j, double dt_prev, double dt_next) {
    const double room = 0.5 * (dt_prev + dt_next);
    for (int i = 0; i < nj; ++i) {
      const double dv = delta[j][i] / dt_next - delta[j - 1][i] / dt_prev;
      if (std::abs(dv) > a[i] * room * (1.0 - 1e-12)) return false;
    }
    return true;
  };
  // Smallest x >= x0 (to 2 %, then bisection) with pred(x); pred holds for large x. The steps
  // are fine because the feasible set need not be an interval (a cruise window, then slower).
  auto grow = [](double x0, auto&& pred) {
    if (pred(x0)) return x0;
    double lo = x0, hi = x0 * 1.02;
    for (int it = 0; !pred(hi); ++it) {
      lo = hi;
      hi *= it < 500 ? 1.02 : 2.0;
    }
    for (int it = 0; it < 30; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (pred(mid)) {
        hi = mid;
      } else {
        lo = mid;
      }
    }
    return hi;
  };
  for (size_t j = m - 2; j >= 1; --j) {  // backward: slow down before slow segments
    dt[j - 1] = grow(dt[j - 1], [&](double x) { return ok_at(j, x, dt[j]); });
  }
  for (size_t j = 1; j + 1 < m; ++j) {  // forward: guarantees every interior bound
    dt[j] = grow(dt[j], [&](double x) { return ok_at(j, dt[j - 1], x); });
  }
  return dt;
}

std::vector<Waypoint> Assemble(const Path& q, const std::vector<Eigen::VectorXd>& delta,
                               const std::vector<double>& dt) {
  const size_t m = q.size();
  const Eigen::Index n = q.front().size();
  std::vector<Waypoint> out(m);
  double t = 0.0;
  for (size_t j = 0; j < m; ++j) {
    Waypoint& w = out[j];
    w.q = q[j];
    w.t = t;
    w.qdot = Eigen::VectorXd::Zero(n);
    if (j > 0 && j + 1 < m) w.qdot = 0.5 * (delta[j - 1] / dt[j - 1] + delta[j] / dt[j]);
    if (j + 1 < m) t += dt[j];
  }
  return out;
}

}  // namespace parametrize

absl::StatusOr<TimedTrajectory> Parametrize(const Path& path, const DistanceFn& distance,
                                            const JointLimits& limits, const SpeedParams& speed,
                                            const std::vector<double>& period) {
  if (auto st = parametrize::CheckInputs(path, limits, speed, period); !st.ok()) return st;
  const Eigen::Index n = path.front().size();
  // Points kept: duplicates dropped, cut before the first point (after q_0) below d_secu.
  parametrize::KeptPoints kept = parametrize::KeepPoints(path, distance, limits, speed, period);
  TimedTrajectory out;
  out.stopped_early = kept.stopped_early;
  out.path_points_used = kept.q.size();
  const Path& q = kept.q;
  const size_t m = q.size();
  if (m == 1) {
    out.waypoints.push_back({q[0], Eigen::VectorXd::Zero(n), 0.0});
    return out;
  }
  std::vector<Eigen::VectorXd> delta(m - 1);
  for (size_t j = 0; j + 1 < m; ++j) delta[j] = Diff(q[j], q[j + 1], period);
  // Work with segment rates r_j = 1 / dt_j (V_j = delta_j r_j): upper bounds, then the
  // backward and forward passes; the duration-growing fallback if that is not feasible.
  std::vector<double> r = parametrize::RateBounds(delta, kept.cap, limits.max_acceleration);
  std::vector<double> dt(m - 1, 0.0);
  if (parametrize::ShapeRates(delta, limits.max_acceleration, r)) {
    for (size_t j = 0; j + 1 < m; ++j) dt[j] = 1.0 / r[j];
  } else {
    dt = parametrize::FallbackDurations(delta, kept.cap, limits.max_acceleration);
  }
  out.waypoints = parametrize::Assemble(q, delta, dt);
  return out;
}

SmoothedPath SmoothBSpline(const Path& path, int samples_per_span, const DistanceFn& distance,
                           double d_secu, const std::vector<double>& period) {
  SmoothedPath out{.path = path, .smoothed = false};
  if (path.size() < 3 || samples_per_span < 1) return out;
  // Unwrap periodic joints so the control polygon is continuous.
  Path c;
  c.reserve(path.size() + 4);
  c.push_back(path[0]);
  c.push_back(path[0]);
  c.push_back(path[0]);
  for (size_t k = 1; k < path.size(); ++k)
    c.push_back(c.back() + Diff(path[k - 1], path[k], period));
  c.push_back(c.back());
  c.push_back(c.back());
  Path samples;
  for (size_t s = 0; s + 3 < c.size(); ++s) {
    const int last = s + 4 == c.size() ? samples_per_span : samples_per_span - 1;
    for (int k = 0; k <= last; ++k) {
      const double u = static_cast<double>(k) / samples_per_span;
      const double u2 = u * u, u3 = u2 * u;
      Eigen::VectorXd p = ((1 - u) * (1 - u) * (1 - u) * c[s] + (3 * u3 - 6 * u2 + 4) * c[s + 1] +
                           (-3 * u3 + 3 * u2 + 3 * u + 1) * c[s + 2] + u3 * c[s + 3]) /
                          6.0;
      if (!(distance(p) >= d_secu)) return out;
      if (samples.empty() || (p - samples.back()).cwiseAbs().maxCoeff() > 0.0) samples.push_back(p);
    }
  }
  out.path = std::move(samples);
  out.smoothed = true;
  return out;
}

}  // namespace ilot::trajectory
