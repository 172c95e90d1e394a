// The kinematic cell simulator: steps a Scenario through time, moves people, carts and the
// robot (along a commanded trajectory, within joint limits, with a speed override and a
// protective stop), renders every sensor when it is due and reports ground truth.
//   auto sim = CellSimulator::Create(scenario);  // copies the scenario
//   for (;;) for (const sensors::SensorBundle& b : sim->Step(0.05)) rig.Feed(b);   // 20 Hz
//   stepping GroundTruth gt = sim->Truth();     // min human-robot distance, contact, true capsules
// Time is integer nanoseconds; sensor k fires at phase + n / rate; the robot's joint state is
// published every 1 / joint_rate_hz (>= 100 Hz). Everything is deterministic for a given
// scenario seed and call sequence (not for a given wall clock). Not thread-safe.
#pragma once
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/scenario/scenario.h"
#include "ilot/sensors/sensor_frame.h"
#include "ilot/sim/scene.h"
#include "ilot/sim/sensors.h"

namespace ilot::scenario {

/// Waypoints with times relative to the trajectory's start (first t_s may be > 0: the robot
/// moves there from where it is). Joint-space linear interpolation between waypoints.
struct JointTrajectory {
  struct Point {
    double t_s = 0.0;
    std::vector<double> q;
  };
  std::vector<Point> points;
  bool loop = false;  ///< repeat (the last point must equal the first)
};

struct PersonTruth {
  int person = 0;
  sim::HumanPose pose;
  std::vector<sim::Capsule> capsules_W;
  int zone = -1;  ///< index of the zone holding the person's floor position, -1 if none
};

struct GroundTruth {
  std::int64_t stamp_ns = 0;
  std::vector<PersonTruth> people;
  /// Minimum distance between any robot shape and any human capsule (+inf without people).
  double min_human_robot_distance_m = 0.0;
  bool contact = false;  ///< min distance <= 0
  /// True while a person's floor position is inside a robot-only zone.
  bool human_in_robot_only_zone = false;
};

struct SimOptions {
  double joint_rate_hz = 100.0;
  /// Follow the scenario's robot cycle from t = 0 if it has one.
  bool run_cycle = true;
  /// Sensors due at one instant are rendered on up to this many threads (each has its own
  /// noise stream: the frames do not depend on it). 1..16.
  int render_threads = 1;
};

class CellSimulator {
 public:
  /// InvalidArgument for joint_rate_hz < 100.
  static absl::StatusOr<std::unique_ptr<CellSimulator>> Create(const Scenario& scenario,
                                                               SimOptions options = {});

  /// Advances time by dt_s (rounded to ns) and returns the bundles stamped in (t, t + dt], in
  /// time order. Rendering happens at each bundle's own time (people, carts, robot moved there).
  std::vector<sensors::SensorBundle> Step(double dt_s);

  /// Replaces the commanded trajectory, starting now. InvalidArgument (nothing changes) for a
  /// wrong joint count, non-increasing or negative times, a value outside the joint limits, or
  /// a loop whose last point differs from the first. Leading points where the robot already is
  /// (every joint within kReachedTolerance) count as reached: the robot goes on from the last of
  /// them at once (the later points keep their times after it), so a planner that re-sends its
  /// plan faster than the plan's first segment lasts does not hold the robot at that point.
  absl::Status SetTrajectory(JointTrajectory trajectory);
  static constexpr double kReachedTolerance = 1e-3;  ///< rad or m
  /// Trajectory time advances at `factor` times real time; clamped to [0, 1].
  void SetSpeedOverride(double factor);
  /// While engaged the robot holds still, whatever the override; releasing resumes.
  void SetProtectiveStop(bool engaged);
  /// A second hold, independent of the protective stop (the controller's supervisor watchdog):
  /// the robot moves only while neither is engaged; releasing resumes the trajectory.
  void SetSupervisorStop(bool engaged);
  /// Sensor `sensor` (index in the scenario) emits no frame stamped before `until_ns` (simulated
  /// time; its schedule runs on, so it resumes on its own grid of times). A later call replaces
  /// the earlier one; until_ns <= now ends the silence. InvalidArgument for an unknown index.
  absl::Status SilenceSensor(int sensor, std::int64_t until_ns);

  std::int64_t now_ns() const { return now_ns_; }
  double now_s() const { return static_cast<double>(now_ns_) * 1e-9; }
  const std::vector<double>& joint_positions() const { return q_; }
  /// Joint velocity over the last internal step (rad/s or m/s).
  const std::vector<double>& joint_velocities() const { return qdot_; }
  double speed_override() const { return override_; }
  bool protective_stop() const { return stopped_; }
  bool supervisor_stop() const { return supervisor_stopped_; }
  /// True when the current trajectory has finished (always false for a loop).
  bool trajectory_done() const;

  /// Ground truth at now (never consumed by the pipeline).
  GroundTruth Truth() const;
  /// The full scene at now (static + carts + people + robot), for tests and renders.
  sim::Scene SceneNow() const;
  const Scenario& scenario() const { return scenario_; }

  /// The scenario's cycle as a looping trajectory (nullopt if it has none).
  static std::optional<JointTrajectory> CycleTrajectory(const Scenario& scenario);

 private:
  /// Every joint of q within kReachedTolerance of the robot's position.
  bool AtRobot(const std::vector<double>& q) const;
  CellSimulator(const Scenario& scenario, SimOptions options);
  void AdvanceRobot(std::int64_t to_ns);
  std::vector<double> TrajectoryAt(double tau_s) const;
  sim::Scene SceneAt(double t_s) const;

  Scenario scenario_;
  SimOptions options_;
  sim::Scene static_scene_;
  std::vector<std::unique_ptr<sim::Behaviour>> behaviours_;
  std::vector<sim::DepthCamera> tofs_;  // per kTof sensor, in sensor order
  std::vector<sim::RgbCamera> rgbs_;
  std::vector<sim::Lidar> lidars_;
  std::vector<int> device_of_sensor_;       // index into tofs_/rgbs_/lidars_
  std::vector<std::int64_t> sensor_count_;  // events emitted per sensor
  std::vector<std::int64_t> silent_until_;  // per sensor: no frame stamped before this
  std::int64_t joint_count_ = 0;            // joint states emitted
  std::int64_t now_ns_ = 0;
  std::int64_t robot_ns_ = 0;  // time up to which the robot has been integrated
  std::optional<JointTrajectory> trajectory_;
  std::vector<double> traj_start_q_;
  double tau_s_ = 0.0;  // trajectory time
  double override_ = 1.0;
  bool stopped_ = false;
  bool supervisor_stopped_ = false;
  std::vector<double> q_, qdot_;
};

/// Distance between a (convex) robot shape and a capsule's surface; <= 0 when they touch or
/// overlap (then it is minus the overlap depth, at most the capsule's radius).
double ShapeCapsuleDistance(const robot::Shape& shape, const sim::Capsule& capsule);

/// The robot shapes as scene primitives (label robot).
void AddRobotToScene(const std::vector<robot::Shape>& shapes_W, sim::Scene* scene);

}  // namespace ilot::scenario
