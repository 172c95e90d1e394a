// A cell scenario: the robot and its base pose, static machines (background), movable
// obstacles on a schedule, zones, named stations, sensors and scripted people. Loaded from the
// YAML files in scenarios/ (format: scenarios/README.md); errors name file:line:column, the
// field and the problem, like robot files.
//   absl::StatusOr<Scenario> sc = Scenario::Load("scenarios/baxter-table.yaml");
//   std::unique_ptr<sim::Behaviour> walk = sc->people[0].MakeBehaviour();
//   sim::Scene scene = sc->StaticScene();          // background + static obstacles
// Immutable after loading; share freely across threads.
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/risk/monitor_config.h"
#include "ilot/robot/robot_model.h"
#include "ilot/sensors/sensor_frame.h"
#include "ilot/sim/human.h"
#include "ilot/sim/scene.h"
#include "ilot/sim/sensors.h"

namespace ilot::scenario {

/// A rigid primitive of the cell, in W (static objects) or in its object's frame (movables).
struct Solid {
  std::string name;
  sim::Shape shape;
  sim::Rgb colour;
  /// Background only (`robot_body: true`): part of the robot's own fixed body (Baxter's torso, a
  /// pedestal the arm is bolted to). Perception labels its cells robot, not background: the
  /// robot's own structure is no C-space obstacle (self-collision is the controller's job,
  /// THESIS-DIGEST.md §2), else its inflated cells would touch every configuration.
  bool robot_body = false;
};

/// Pose of a movable object at a schedule time. The object is present from this key until the
/// next key; while present and the next key is present too, its pose interpolates linearly.
struct MovableKey {
  double t_s = 0.0;
  Eigen::Vector2d xy_W = Eigen::Vector2d::Zero();
  double yaw_rad = 0.0;
  bool present = true;
};

/// A cart or similar: solids in its own frame (z up, origin on the floor) and a schedule.
struct Movable {
  std::string name;
  std::vector<Solid> solids;
  std::vector<MovableKey> schedule;  ///< sorted by t_s, at least one key
  /// Pose of the object frame in W at t_s, or nullopt while absent.
  std::optional<Eigen::Isometry3d> PoseAt(double t_s) const;
};

enum class ZoneKind { kRobotOnly, kCollaborative, kHumanOnly };
const char* ToString(ZoneKind kind);

/// Vertical prism over a simple polygon in the floor plane.
struct Zone {
  std::string name;
  ZoneKind kind = ZoneKind::kCollaborative;
  std::vector<Eigen::Vector2d> polygon_W;
  double z_min_m = 0.0, z_max_m = 2.5;
  bool Contains(const Eigen::Vector3d& p_W) const;
};

/// How the tool point arrives at a station (scenarios/README.md, `approach:`): the last
/// `distance_m` in a straight line along `direction`, exact-checked at collaborative speed, and
/// back along it for the retreat (planning::PlanApproach).
struct StationApproach {
  enum class Frame { kBase, kTool };
  /// Unit vector: in the robot base frame 0 (kBase) or the flange frame at the station (kTool).
  Eigen::Vector3d direction = Eigen::Vector3d(0, 0, -1);
  Frame frame = Frame::kBase;
  double distance_m = 0.10;  ///< finite, in (0, kMaxApproachM]
};
inline constexpr double kMaxApproachM = 0.5;

/// What a station is for (optional `kind:`; missions may pick or place at any station).
enum class StationKind { kVia, kPick, kPlace };
const char* ToString(StationKind kind);

/// A named robot configuration (full joint vector, rad / m).
struct Station {
  std::string name;
  std::vector<double> q;
  StationKind kind = StationKind::kVia;
  std::optional<StationApproach> approach;  ///< none: the station is reached through the grid
  /// The approach direction in the robot base frame 0 at this station (the tool frame's resolved
  /// by forward kinematics of `robot` at q); nullopt without an approach.
  std::optional<Eigen::Vector3d> ApproachDirection0(const robot::RobotModel& robot) const;
};

struct SensorSpec {
  std::string name;
  sensors::SensorKind kind = sensors::SensorKind::kTof;
  double rate_hz = 15.0;
  double phase_s = 0.0;        ///< first frame at phase_s, then every 1 / rate_hz
  sim::DepthCameraConfig tof;  ///< kTof (seed filled from the scenario seed)
  sim::RgbCameraConfig rgb;    ///< kRgb
  /// kRgb only: index of the ToF sensor this camera is registered to (same pixels), or -1.
  int registered_to = -1;
  sim::LidarConfig lidar;  ///< kLidar
};

/// One step of a person's script; the last step runs forever.
struct BehaviourStep {
  enum class Type { kWalk, kStandAndReach, kWander };
  Type type = Type::kWalk;
  double duration_s = 0.0;  ///< 0 = until the end of a walk (walk) / forever (last step)
  // walk
  std::vector<Eigen::Vector2d> waypoints_W;
  bool loop = false;
  std::optional<double> final_heading_rad;
  // stand and reach
  Eigen::Vector2d position_W = Eigen::Vector2d::Zero();
  double heading_rad = 0.0;
  double period_s = 3.0, reach_s = 1.5;
  double reach_max = 1.0;  ///< 1 = arm horizontal; 0.5 = arm 45 degrees down (over a table)
  bool both_arms = false;
  // wander
  std::vector<Eigen::Vector2d> polygon_W;  ///< from the named zone
  std::uint64_t seed = 1;
  double speed_mps = 1.0;  ///< walk, wander
};

struct Person {
  std::string name;
  sim::Rgb colour;
  sim::BodyDims body;
  std::vector<BehaviourStep> script;
  /// A fresh, deterministic behaviour for this script.
  std::unique_ptr<sim::Behaviour> MakeBehaviour() const;
};

/// Repeating pick-and-place cycle between stations, the robot's default program.
struct RobotCycle {
  std::vector<int> stations;  ///< indices into Scenario::stations
  double move_s = 2.0;        ///< per move between consecutive stations
  double dwell_s = 1.0;       ///< standing at each station
};

struct Scenario {
  std::string name;
  std::string source;      ///< file the scenario came from
  std::string yaml_text;   ///< its text (recorded in logs)
  std::string robot_path;  ///< resolved robot model file
  std::string robot_text;  ///< its text (recorded in logs)
  std::uint64_t seed = 1;
  robot::RobotModel robot;
  /// Pose in the cell W of the robot file's own world frame (`robot.base` of the scenario);
  /// the robot's base frame 0 is at X_W_R * robot.X_W0().
  Eigen::Isometry3d X_W_R = Eigen::Isometry3d::Identity();
  std::vector<double> q_initial;
  std::optional<RobotCycle> cycle;
  std::vector<Solid> background;
  std::vector<Solid> obstacles;  ///< static, not background (e.g. parts on a table)
  std::vector<Movable> movables;
  std::vector<Zone> zones;
  std::vector<Station> stations;
  std::vector<SensorSpec> sensors;
  std::vector<Person> people;
  /// The perception grid: axis-aligned in the ROBOT BASE frame 0 (robot-centred, like the LUT's
  /// workspace grid). Defaults to the robot file's `reference_grid`, so perception's grid deltas
  /// feed that robot's LUT.
  grid::WorkspaceGrid grid;
  /// The safety monitor's constants for this cell (`safety:`, risk/monitor_config.h).
  risk::MonitorSection safety;

  /// Pose of the robot base frame 0 (the LUT's and the perception grid's frame) in the cell W.
  Eigen::Isometry3d X_W0() const { return X_W_R * robot.X_W0(); }

  static absl::StatusOr<Scenario> Load(const std::string& path);
  /// `source` names the text in errors and resolves a relative robot path. If robot_text is
  /// given it is used instead of reading the robot file (replay of a recording).
  static absl::StatusOr<Scenario> Parse(const std::string& yaml_text, const std::string& source,
                                        std::optional<std::string> robot_text = std::nullopt);

  /// Background and static obstacles as a scene (label background / obstacle).
  sim::Scene StaticScene() const;
  /// Background and static obstacles as robot::Shape in the robot base frame 0 (exact checks
  /// of planning next to surfaces, planning::ExactChecker::SetStatic).
  std::vector<robot::Shape> StaticShapes0() const;
  /// World-frame collision shapes of the robot at the full joint vector q.
  std::vector<robot::Shape> RobotShapesW(std::span<const double> q) const;
  /// The same shapes in the robot base frame 0.
  std::vector<robot::Shape> RobotShapes0(std::span<const double> q) const;
  int FindStation(const std::string& name) const;  ///< -1 if absent
  int FindZone(const std::string& name) const;     ///< -1 if absent
};

/// OK when `planning_robot` (a service's --robot: the model planning uses, e.g. a fixed-wrist
/// variant) has the scenario robot's joints, by name and in order; else InvalidArgument saying so.
absl::Status CheckPlanningRobot(const Scenario& scenario, const robot::RobotModel& planning_robot);

}  // namespace ilot::scenario
