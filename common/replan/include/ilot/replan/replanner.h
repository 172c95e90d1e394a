// Online replanning at sensor rate (THESIS-DIGEST.md §4-§6): each C-space update (obstacle and
// human C-grids) refreshes the distance maps (D, D_human, D_adapt); each replan runs the skeleton
// A* from the robot's current configuration to the goal (the skeleton memo is kept between
// updates, so unchanged regions are not re-evaluated), fuses the new path with the remainder of
// the current one (beta formula), and time-parametrises it with speed modulation.
//
//   auto dut = Replanner::Create(robot, {});
//   dut->Update(obstacle, human);
//   ReplanResult r = dut->Replan(q_now, q_goal);   // r.trajectory.waypoints -> controller
//
// Joint limits count as walls in the distance maps (maps::UpdateMaps), so the skeleton and the
// speed modulation keep away from the limits too.
// Units: joints rad (m); D in C-cells; times s / ms (measured on the injected util::Clock).
// Threading: one instance per thread.
#pragma once
#include <optional>
#include <span>
#include <string>

#include "absl/status/statusor.h"
#include "ilot/maps/cspace_maps.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/planning/near.h"
#include "ilot/robot/robot_model.h"
#include "ilot/trajectory/trajectory.h"
#include "ilot/util/clock.h"

namespace ilot::replan {

struct ReplanOptions {
  double delta = 2.0;                 ///< skeleton margin, C-cells
  float k_h = 1.5F;                   ///< human factor of D_adapt
  trajectory::FusionParams fusion{};  ///< period is filled from the robot
  double lambda = 0.5;                ///< rad/s per sqrt(C-cell)
  double d_secu = 1.0;                ///< C-cells
  double collaborative_max = 1.0;     ///< rad/s per joint
  double max_velocity = 2.0;          ///< rad/s
  double max_acceleration = 10.0;     ///< rad/s^2
  int threads = 2;                    ///< distance-map threads
  /// Pull the skeleton path taut where that costs no speed (planning::ShortcutAboveClearance at
  /// the saturation clearance (collaborative_max / lambda)^2). Checked on the final trajectory:
  /// the raw skeleton path is fused and timed too, and kept if it reaches the goal sooner.
  bool taut = true;
  /// A goal in a C-obstacle cell is approached: the plan ends at the nearest clear C-cell when
  /// it is at most this far (C-cells; the status stays kGoalInCollision, with the detour in the
  /// reason). The cells the arm hides from every camera are unknown, hence C-obstacles, until
  /// the arm moves; approaching lets the cameras see them. 0: refuse (stay) as any planner does.
  double goal_detour_cells = 3.0;
  /// When the skeleton planner finds no path (kGoalUnreachable: start or goal in a pocket
  /// thinner than delta), A* over the cells with D > this (planning::InflatedAStar) is tried;
  /// 0: no fallback.
  double fallback_delta = 0.5;
  /// With an exact checker (Replan's `exact`): a start or goal whose C-cell is a C-obstacle but
  /// whose exact configuration is clear by near.margin_m is joined to the nearest free C-cell by
  /// an exact-checked straight segment (planning::PlanNear, issue 14) instead of being refused
  /// or detoured. The C-space is conservative by a C-cell and an inflated workspace cell: the
  /// arm's own shadow (cells it hides from every camera, unknown) makes the C-cells next to the
  /// robot C-obstacles though nothing is within centimetres of the real bodies. The connecting
  /// segments are driven at the speed of clearance max(d_secu, (near.connect_speed_scale *
  /// collaborative_max / lambda)^2) C-cells, never faster than the speed modulation elsewhere,
  /// and such a plan is not fused with the previous path (only the checked segments are driven).
  /// The grid part is trusted as a plan without exact checks is (grid_check_below_cells 0), and
  /// one grid plan is made (max_plans 1): exact checks of grid edges and re-plans from other
  /// connecting cells cost 100s of ms on Baxter (`ilot-bench blockers --drive --exact`).
  planning::NearOptions near{.grid_check_below_cells = 0.0, .max_plans = 1};
  /// With an exact checker and an end in a C-obstacle cell: a goal within this many C-cells of
  /// the robot along every axis is driven to on the straight joint segment from where the robot
  /// is, when that segment passes the exact check (near.connect_margin_m) and the goal is clear
  /// by near.margin_m; at the connection's speed.
  double direct_goal_cells = 2.0;
};

struct ReplanResult {
  planning::PlanStatus status = planning::PlanStatus::kInvalidInput;
  std::string reason;
  trajectory::Path path;                   ///< fused, densified path (start = current q)
  trajectory::TimedTrajectory trajectory;  ///< waypoints with speeds and times
  std::vector<double> clearance;           ///< D_adapt at every waypoint, C-cells
  double maps_ms = 0, plan_ms = 0, total_ms = 0;
  bool fused = false;  ///< blended with the previous path
  /// Start / goal joined by exact-checked segments (ReplanOptions::near).
  bool start_connected = false, goal_connected = false;
};

class Replanner {
 public:
  /// `clock` times the maps and replans (maps_ms, total_ms); not owned, it must outlive this.
  static absl::StatusOr<Replanner> Create(const robot::RobotModel& robot, ReplanOptions options,
                                          const util::Clock& clock = util::RealClock::Instance());
  /// New C-space state (uint8 grids in the robot's C-space order, != 0 occupied).
  absl::Status Update(std::span<const uint8_t> obstacle, std::span<const uint8_t> human);
  /// Plans from `current` to `goal` (planning joints). On failure the result holds the reason
  /// and a trajectory that stays at `current`. `stop` (e.g. "a newer C-space update arrived")
  /// ends the plan early with PlanStatus::kStopped: the result then stays at `current` too, and
  /// the previous path is kept for the next replan's fusion.
  /// `exact` (optional, the current semantic grid set): connects a start / goal in a C-obstacle
  /// cell by exact-checked segments (ReplanOptions::near); the result's reason says so.
  ReplanResult Replan(const Eigen::VectorXd& current, const Eigen::VectorXd& goal,
                      const planning::StopCondition& stop = {},
                      const planning::ExactChecker* exact = nullptr);
  /// Whether the C-cell of `current` or of `goal` is a C-obstacle (occupied or D <= 0): only
  /// then does Replan use an exact checker (a caller may prepare one for it only then).
  [[nodiscard]] bool EndsBlocked(const Eigen::VectorXd& current, const Eigen::VectorXd& goal) const;
  /// Forgets the current path (a new goal starts without fusion).
  void Reset() { previous_.reset(); }
  [[nodiscard]] const maps::CSpaceMaps& maps() const { return maps_; }
  [[nodiscard]] double ClearanceAt(const Eigen::VectorXd& q) const;

 private:
  Replanner() = default;
  const util::Clock* clock_ = nullptr;  // never null after Create
  ReplanOptions options_;
  std::vector<double> period_;
  std::vector<double> period_step_;  ///< C-cell size per planning axis (rad or m)
  maps::CSpaceMaps maps_;
  std::unique_ptr<planning::SkeletonAStar> planner_;
  std::unique_ptr<planning::InflatedAStar> fallback_;  ///< null when fallback_delta <= 0
  std::optional<trajectory::Path> previous_;
  double last_maps_ms_ = 0;
};

}  // namespace ilot::replan
