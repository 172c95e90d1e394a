// The safety monitor's policy (the only component that may say no to the robot; ARCHITECTURE.md):
// from the joint state, perception's human cells and tracked people, the planned trajectory and
// the liveness of every input, each Tick decides the speed override and the protective stop.
//
//   auto m = SafetyMonitor::Create(robot, grid, config, inputs, clock);
//   m->OnJoints(source_ns, q, qdot);  m->OnGrid(source_ns, cells, labels, snapshot);
//   m->OnPeople(source_ns, people);   m->OnPlan(source_ns, plan);   m->OnInput(i, source_ns);
//   Decision d = m->Tick();           // -> controller: d.stop ? ProtectiveStop : override
//
// Policy, in order (the first that applies gives the reason):
//  1. stale:<input>   an input older than its deadline (Watchdogs). Latched. "trajectory" counts
//                     only while the robot follows a plan that has not reached its end (an
//                     idle planner sends nothing).
//  2. zone:<zone>     a tracked person's floor position, or a human cell below leg height, inside
//                     a robot_only zone. Latched.
//  3. separation:<cp> ISO/TS 15066 SSM: at a control point the separation margin D' (ssm.h) is
//                     <= 0. Released by itself once every control point has a positive margin
//                     for `release_hold_s` (automatic restart is what SSM allows).
//  Latched stops are released when their cause is gone and every input is fresh for
//  `release_hold_s`, and, with `reset_required`, only after Reset() (an operator's).
//  Otherwise the override is the smallest allowed / planned speed ratio over control points and
//  people, in [0, 1].
// Separation at a control point: the lower of (a) the human-cell field's conservative distance
// and (b) the horizontal distance to each tracked person's body cylinder, minus the control
// point's body radius. v_h: the default speed, or a tracked person's measured one when it is
// larger (SsmParams). The planned speed at a control point: the largest Cartesian speed along
// the planned trajectory from the waypoint nearest the current joint state over the next
// T_r + T_s of trajectory time, by forward kinematics, and at least the measured speed divided
// by the override in force (so motion the monitor was not shown a plan for is limited too).
// Every decision that changes something (stop, release, reason, an override step of at least
// `log_override_step`) is appended to a bounded log with the ages of its inputs.
// Time: Tick's now is clock.UnixNs(); the source times fed in are in the same base. Not
// thread-safe: the service calls it under one mutex.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/risk/control_points.h"
#include "ilot/risk/fischer.h"
#include "ilot/risk/human_field.h"
#include "ilot/risk/ssm.h"
#include "ilot/risk/watchdog.h"
#include "ilot/robot/robot_model.h"
#include "ilot/util/clock.h"

namespace ilot::risk {

enum class ZoneKind { kRobotOnly, kCollaborative, kHumanOnly };

/// A vertical prism over a polygon in the floor plane of the robot base frame 0.
struct MonitorZone {
  std::string name;
  ZoneKind kind = ZoneKind::kCollaborative;
  std::vector<Eigen::Vector2d> polygon_0;
};

/// Is p inside the polygon (even-odd rule; points on the boundary count as inside)?
bool InPolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);

struct MonitorConfig {
  SsmParams ssm;
  FischerParams fischer;
  double person_radius_m = 0.25;  ///< a tracked person as a vertical cylinder about the track
  double person_height_m = 2.0;   ///< above the floor
  double floor_z_m = 0.0;         ///< the floor's height in frame 0
  double leg_height_m = 0.5;      ///< human cells below this (above the floor) are legs (zones)
  std::vector<MonitorZone> zones;
  bool reset_required = false;  ///< latched stops need Reset() after their cause is gone
  double release_hold_s = 0.2;  ///< causes must stay gone this long before a release
  std::size_t log_capacity = 4096;
  double log_override_step = 0.05;

  [[nodiscard]] absl::Status Validate() const;
};

struct InputSpec {
  std::string name;  ///< "joints", "grid", "people", "cspace", "trajectory", "sensor:<name>"
  int64_t deadline_ns = 0;
};

/// The planned motion the controller executes: full joint vectors, velocities, times.
struct PlannedMotion {
  std::vector<std::vector<double>> q, qdot;
  std::vector<double> t_s;
};

struct TrackedHuman {
  int id = -1;
  Eigen::Vector2d position_0 = Eigen::Vector2d::Zero();  ///< floor position, frame 0
  Eigen::Vector2d velocity_0 = Eigen::Vector2d::Zero();
};

struct InputAge {
  int input = 0;
  int64_t age_ns = 0;  ///< INT64_MAX: never arrived
};

struct ControlPointRisk {
  std::string name;
  Eigen::Vector3d p_0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d human_0 = Eigen::Vector3d::Zero();  ///< the nearest human point (if any)
  std::string human_source;    ///< "cells", "track:<id>", or "" without people
  double separation_m = 0;     ///< +inf without people
  double human_speed_mps = 0;  ///< v_h used
  double planned_speed_mps = 0;
  double allowed_speed_mps = 0;
  double margin_m = 0;  ///< D' (ssm.h), +inf without people
  Ksp ksp;
};

struct Decision {
  uint64_t sequence = 0;  ///< of the decision (every Tick), from 1
  int64_t time_ns = 0;
  double speed_override = 1.0;  ///< in [0, 1]; 0 while stopped
  bool stop = false;            ///< protective stop engaged
  std::string reason;           ///< of the stop, or "ssm" / "" for a free override
  bool changed = false;         ///< differs from the previous decision (then logged)
  bool awaiting_reset = false;  ///< latched stop whose cause is gone, waiting for Reset()
  int64_t source_ns = 0;        ///< newest source time of the human data it used
  std::vector<InputAge> ages;
  std::vector<ControlPointRisk> points;
};

class SafetyMonitor {
 public:
  /// InvalidArgument for a robot without control points, a bad config or input list.
  static absl::StatusOr<std::unique_ptr<SafetyMonitor>> Create(const robot::RobotModel& robot,
                                                               const grid::WorkspaceGrid& grid,
                                                               MonitorConfig config,
                                                               const std::vector<InputSpec>& inputs,
                                                               const util::Clock& clock);

  /// Index of an input by name, -1 if not configured.
  [[nodiscard]] int input(std::string_view name) const { return watchdogs_.Find(name); }
  /// Liveness of any input (sensors, C-space updates). InvalidArgument for a bad index or a
  /// future timestamp (Watchdogs::Feed).
  absl::Status OnInput(int input, int64_t source_ns);
  /// Full joint vector and velocities (empty = unknown, taken as 0). InvalidArgument for wrong
  /// sizes or non-finite values. Feeds the "joints" input.
  absl::Status OnJoints(int64_t source_ns, std::span<const double> q, std::span<const double> qdot);
  /// Grid delta (HumanField::Apply). Feeds "grid".
  absl::Status OnGrid(int64_t source_ns, std::span<const uint32_t> cells,
                      std::span<const uint8_t> labels, bool snapshot);
  /// The grid's source has fused its inputs up to `source_ns` and sent every change up to then,
  /// none since (perception sends only changes: in a still cell no delta comes; its people
  /// update follows every fused update). Feeds "grid" like an empty delta.
  absl::Status OnGridCurrent(int64_t source_ns) { return OnGrid(source_ns, {}, {}, false); }
  /// Current tracked people (replaces the previous set). Feeds "people". InvalidArgument for a
  /// non-finite position or velocity.
  absl::Status OnPeople(int64_t source_ns, std::vector<TrackedHuman> people);
  /// The trajectory now sent to the controller. Feeds "trajectory". InvalidArgument for
  /// inconsistent sizes or non-finite values.
  absl::Status OnPlan(int64_t source_ns, PlannedMotion plan);

  /// Decides at clock.UnixNs().
  Decision Tick();
  /// Operator reset: releases a latched stop whose cause is gone. FailedPrecondition naming the
  /// cause while it persists; OK (no effect) without a latched stop.
  absl::Status Reset();

  [[nodiscard]] const std::deque<Decision>& log() const { return log_; }
  [[nodiscard]] const Decision& last() const { return last_; }
  [[nodiscard]] const Watchdogs& watchdogs() const { return watchdogs_; }
  [[nodiscard]] const MonitorConfig& config() const { return config_; }
  [[nodiscard]] const HumanField& field() const { return field_; }

 private:
  SafetyMonitor(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                MonitorConfig config, const util::Clock& clock);
  /// The cause of a latched stop present now ("" if none).
  std::string LatchCause(int64_t now_ns);
  /// Largest planned Cartesian velocity per control point over the lookahead (zero without a
  /// plan).
  std::vector<Eigen::Vector3d> PlannedVelocities();

  const robot::RobotModel& robot_;
  MonitorConfig config_;
  const util::Clock& clock_;
  Stopping stopping_;
  Watchdogs watchdogs_;
  HumanField field_;
  int joints_in_ = -1, grid_in_ = -1, people_in_ = -1, plan_in_ = -1;
  std::vector<double> q_, qdot_;
  std::vector<TrackedHuman> people_;
  std::optional<PlannedMotion> plan_;
  std::size_t plan_index_ = 0;  ///< waypoint nearest the joint state at the last Tick
  int64_t grid_source_ns_ = 0, people_source_ns_ = 0;
  // Stop state.
  std::string latched_;          ///< reason of the latched stop, "" if none
  bool awaiting_reset_ = false;  ///< cause gone, reset required
  int64_t clear_since_ns_ = -1;  ///< when every cause was last seen gone (-1: not clear)
  bool separation_stop_ = false;
  std::string separation_reason_;
  int64_t separation_clear_since_ns_ = -1;
  Decision last_;
  double logged_override_ = 1.0;
  uint64_t sequence_ = 0;
  std::deque<Decision> log_;
};

}  // namespace ilot::risk
