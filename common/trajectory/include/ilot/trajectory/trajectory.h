// Robot trajectory generation from planned C-space paths (THESIS-DIGEST.md §6): dynamic fusion of
// the current and the newly planned path, distance-based speed modulation, time parametrisation
// under per-joint velocity/acceleration limits, and optional cubic B-spline smoothing checked
// against the distance map.
//
//   auto fused = FuseTrajectories(current, fresh, distance_fn, {.horizon = 10, .gamma = 0.5});
//   auto timed = Parametrize(*fused, distance_fn, limits, {.lambda = 0.8, .d_secu = 1.0});
//   for (const Waypoint& w : timed->waypoints) Send(w.q, w.qdot, w.t);
//
// Units: joint values in rad (or m), time in s; D (from `DistanceFn`) in whatever unit the caller
// uses for d_secu and lambda (lambda is speed per sqrt(D unit)). Periodic joints: `period[i]` > 0
// (e.g. 2 pi); differences are then taken the short way round. Positions are never re-wrapped,
// so a DistanceFn must accept any representative (CSpaceGrid::CoordsOf wraps).
// Threading: free functions, reentrant if the DistanceFn is.
#pragma once
#include <functional>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"

namespace ilot::trajectory {

using Path = std::vector<Eigen::VectorXd>;
/// Clearance D at joint values q.
using DistanceFn = std::function<double(const Eigen::VectorXd& q)>;

/// b - a, the short way round on joints with period[i] > 0 (period may be shorter than a).
Eigen::VectorXd Diff(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                     const std::vector<double>& period);

// ---------------------------------------------------------------------------- dynamic fusion
struct FusionParams {
  int horizon = 10;              ///< K: points over which a far-from-obstacle change is blended
  double gamma = 0.5;            ///< steepness of 1 - tanh(gamma D); >= 0
  std::vector<double> period{};  ///< per joint, 0 = not periodic; empty = none
};

/// beta_k = min(1, k/K + 1 - tanh(gamma D)): 1 at D = 0 (new path at once), k/K for large D.
double FusionWeight(int k, int horizon, double gamma, double distance);

/// q*_k = (1 - beta_k) q_k + beta_k q'_k with beta_k from D(q_k) (D of the NEW map).
/// k = 0 is the robot's current point. The result has fresh.size() points; past the end of
/// `current` it is `fresh`. @returns InvalidArgument on empty fresh, size mismatches, K < 1.
absl::StatusOr<Path> FuseTrajectories(const Path& current, const Path& fresh,
                                      const DistanceFn& distance, const FusionParams& params);

// ---------------------------------------------------------------------------- speed modulation
struct SpeedParams {
  double lambda = 1.0;                      ///< sqrt(2 C_brake_min / I_max)
  double d_secu = 0.0;                      ///< no motion where D < d_secu
  std::vector<double> collaborative_max{};  ///< per-joint cap (ISO/TS 15066); empty = none
};

/// Per-joint speed limit at clearance d: 0 if d < d_secu, else min(lambda sqrt(d), cap_i).
Eigen::VectorXd MaxJointSpeed(double distance, int joints, const SpeedParams& params);

// ---------------------------------------------------------------------------- time parametrisation
struct JointLimits {
  Eigen::VectorXd max_velocity;      ///< > 0 per joint
  Eigen::VectorXd max_acceleration;  ///< > 0 per joint
};

struct Waypoint {
  Eigen::VectorXd q;
  Eigen::VectorXd qdot;
  double t = 0.0;
};

struct TimedTrajectory {
  std::vector<Waypoint> waypoints{};
  bool stopped_early = false;   ///< the path entered D < d_secu: it stops before that point
  size_t path_points_used = 0;  ///< input points kept (after dropping duplicates)
};

/// Timing model (what the limits mean): the robot moves between consecutive waypoints at the
/// constant segment velocity V_j = (q_{j+1} - q_j) / (t_{j+1} - t_j), starting and ending at
/// rest. Guaranteed, per joint i: |V_ji| <= min(max_velocity_i, MaxJointSpeed(D(q_j)),
/// MaxJointSpeed(D(q_{j+1}))); at interior waypoints |V_j - V_{j-1}| <= a_i (dt_{j-1} + dt_j) / 2;
/// at both ends |V| <= a_i dt / 2 (from and to rest). Reported qdot_j = (V_{j-1} + V_j) / 2 (0 at
/// the ends). Durations come from the per-segment velocity bound, then a backward pass (slow
/// down early before slow parts) and a forward pass (which alone guarantees the acceleration
/// bounds) — a discrete trapezoid profile. The path is cut before its first point (after q_0)
/// with D < d_secu; if D(q_0) < d_secu the result is q_0 at rest.
absl::StatusOr<TimedTrajectory> Parametrize(const Path& path, const DistanceFn& distance,
                                            const JointLimits& limits, const SpeedParams& speed,
                                            const std::vector<double>& period = {});

/// The steps of Parametrize, each testable on its own (Parametrize = CheckInputs, KeepPoints,
/// RateBounds, ShapeRates or else FallbackDurations, Assemble). delta_j = Diff(q_j, q_{j+1}).
namespace parametrize {
/// InvalidArgument on an empty path, limits <= 0 or of the wrong size, lambda <= 0,
/// d_secu < 0, a period of the wrong size or points of different sizes.
absl::Status CheckInputs(const Path& path, const JointLimits& limits, const SpeedParams& speed,
                         const std::vector<double>& period);
struct KeptPoints {
  Path q{};                            ///< duplicates dropped, cut before D < d_secu
  std::vector<Eigen::VectorXd> cap{};  ///< per point: min(MaxJointSpeed(D), max_velocity)
  bool stopped_early = false;          ///< as TimedTrajectory::stopped_early
};
/// The points Parametrize times: consecutive duplicates dropped; the path is cut before its
/// first point (after q_0) with D < d_secu (q_0 alone if D(q_0) < d_secu). Expects inputs
/// CheckInputs accepts; aborts (ILOT_CHECK) on an empty path or mismatched sizes.
KeptPoints KeepPoints(const Path& path, const DistanceFn& distance, const JointLimits& limits,
                      const SpeedParams& speed, const std::vector<double>& period);
/// Upper bounds of the segment rates r_j = 1 / dt_j: the speed caps of both end points, start
/// and stop from rest on the end segments, and the corner bound at each interior waypoint
/// (equal rates on both sides: |delta_j - delta_{j-1}|_i r^2 <= a_i). 0 where no motion is
/// allowed.
std::vector<double> RateBounds(const std::vector<Eigen::VectorXd>& delta,
                               const std::vector<Eigen::VectorXd>& cap,
                               const Eigen::VectorXd& max_acceleration);
/// The interior acceleration bound at waypoint j (between segments j-1 and j), in rates.
bool RatesRespectAcceleration(const std::vector<Eigen::VectorXd>& delta,
                              const Eigen::VectorXd& max_acceleration, size_t j, double r_prev,
                              double r_next);
/// Backward pass (slow down ahead of slow segments) then forward pass (accelerate within the
/// limits) on the rates, in place. @returns true if every rate is then positive and finite and
/// every interior bound holds.
bool ShapeRates(const std::vector<Eigen::VectorXd>& delta, const Eigen::VectorXd& max_acceleration,
                std::vector<double>& r);
/// Durations grown one segment at a time until every bound holds (the checked fallback).
std::vector<double> FallbackDurations(const std::vector<Eigen::VectorXd>& delta,
                                      const std::vector<Eigen::VectorXd>& cap,
                                      const Eigen::VectorXd& max_acceleration);
/// Waypoints at the accumulated times, qdot_j = (V_{j-1} + V_j) / 2, 0 at both ends.
std::vector<Waypoint> Assemble(const Path& q, const std::vector<Eigen::VectorXd>& delta,
                               const std::vector<double>& dt);
}  // namespace parametrize

// ---------------------------------------------------------------------------- smoothing
struct SmoothedPath {
  Path path{};
  bool smoothed = false;  ///< false: the spline entered D < d_secu, `path` is the raw path
};

/// Uniform cubic B-spline with the path points as control points (end points tripled, so it
/// starts and ends on them), sampled `samples_per_span` times per span. Every sample must have
/// D >= d_secu, else the raw path is returned.
SmoothedPath SmoothBSpline(const Path& path, int samples_per_span, const DistanceFn& distance,
                           double d_secu, const std::vector<double>& period = {});

}  // namespace ilot::trajectory
