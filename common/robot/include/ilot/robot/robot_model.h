// Robot models: Denavit-Hartenberg chains with collision bodies, the planning C-space grid and
// how the other (wrist) joints are handled. Loaded from YAML files in robots/ (format: see
// robots/README.md).
//
//   auto robot = ilot::robot::RobotModel::Load("robots/baxter-right.yaml");
//   auto frames = robot->Forward(robot->FullConfig(q_planning));   // X_W0 .. X_Wn
//
// DH convention (standard, as the thesis and MRPT): T_{k-1,k} = Rot_z(theta_k) Trans_z(d_k)
// Trans_x(r_k) Rot_x(alpha_k), with theta_k = q_k + theta offset (revolute) or d_k = q_k + d
// offset (prismatic). Frame 0 is the robot base, at pose X_W0 in the cell (world) frame.
// Thread-safety: a RobotModel is immutable after loading; share it freely.
#pragma once
#include <Eigen/Geometry>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/robot/shapes.h"

namespace ilot::robot {

enum class JointType { kRevolute, kPrismatic };

struct Joint {
  std::string name;
  JointType type = JointType::kRevolute;
  double d = 0, theta = 0, r = 0, alpha = 0;  ///< DH parameters (m, rad); offsets for q
  double min = 0, max = 0;                    ///< limits (rad or m)
  /// T_{k-1,k}(q).
  [[nodiscard]] Eigen::Isometry3d Transform(double q) const;
  /// The part of T_{k-1,k} that does not move with q, after the joint motion:
  /// Trans_z(d) Trans_x(r) Rot_x(alpha) for revolute (d and theta fixed for prismatic).
  [[nodiscard]] Eigen::Isometry3d FixedPart() const;
};

/// One planning axis of the C-space grid: cell i spans [min + i*step, min + (i+1)*step).
struct CSpaceAxis {
  int joint = 0;  ///< index into RobotModel::joints()
  double min = 0, step = 0;
  int cells = 0;
  bool periodic = false;  ///< a full turn: cell 0 neighbours cell cells-1
  double limit_min = 0, limit_max = 0;
  /// Representative configuration of cell i: its centre, clamped to the joint limits.
  [[nodiscard]] double Center(int i) const;
};

struct Body {
  std::string name;
  int frame = 0;              ///< 0 = base, k = after joint k
  bool envelope = false;      ///< encloses every pose of the non-planning joints (envelope mode)
  bool tool = false;          ///< part of an attached tool / grasped object
  std::vector<Shape> shapes;  ///< in the body's frame
};

enum class WristMode { kEnvelope, kFixed };

/// A point of the robot the safety monitor watches (THESIS-DIGEST.md §7: shoulder, wrist,
/// effector), with the radius of the robot body around it.
struct ControlPoint {
  std::string name;
  int frame = 0;  ///< 0 = base, k = after joint k (the flange: the last frame with its offset)
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< in that frame, m
  double radius_m = 0;                          ///< body radius (D_corpsR), m
};

/// One sample of the robot maker's stopping data (ISO 10218-1 annex B): from `speed_mps` at a
/// point, a protective stop takes `distance_m` and `time_s`.
struct StopSample {
  double speed_mps = 0, distance_m = 0, time_s = 0;
};

/// The robot file's `safety:` block (robots/README.md).
struct SafetyData {
  std::vector<ControlPoint> control_points;
  /// Deceleration of a protective stop at a control point, m/s^2 (> 0).
  double deceleration_mps2 = 0;
  /// Optional maker's data, increasing speeds; a stop is taken as the longer of the two.
  std::vector<StopSample> stopping_table;
  double moving_mass_kg = 0;  ///< effective moving mass (Fischer's severity), kg
};

/// A tool or grasped object: shapes in the flange frame.
struct Part {
  std::string name;
  std::vector<Shape> shapes;
  static absl::StatusOr<Part> Load(const std::string& path);
  static absl::StatusOr<Part> Parse(const std::string& yaml_text, const std::string& source);
};

class RobotModel {
 public:
  static absl::StatusOr<RobotModel> Load(const std::string& path);
  /// `source` names the text in error messages (a file path).
  static absl::StatusOr<RobotModel> Parse(const std::string& yaml_text, const std::string& source);

  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] const std::vector<Joint>& joints() const { return joints_; }
  [[nodiscard]] const std::vector<CSpaceAxis>& axes() const { return axes_; }
  [[nodiscard]] const std::vector<Body>& bodies() const { return bodies_; }
  [[nodiscard]] const Eigen::Isometry3d& X_W0() const { return X_W0_; }
  [[nodiscard]] WristMode wrist_mode() const { return wrist_mode_; }
  /// The workspace grid the robot file proposes for its LUT (`reference_grid`), if any.
  [[nodiscard]] const std::optional<grid::WorkspaceGrid>& reference_grid() const {
    return reference_grid_;
  }
  /// Control points and stopping data (empty control_points when the file has no `safety:`).
  [[nodiscard]] const SafetyData& safety() const { return safety_; }
  [[nodiscard]] int planning_dofs() const { return static_cast<int>(axes_.size()); }
  /// The wrist centre (envelope mode): a point of planning frame wrist_center_frame().
  [[nodiscard]] int wrist_center_frame() const { return wrist_center_frame_; }
  [[nodiscard]] const Eigen::Vector3d& wrist_center() const { return wrist_center_; }
  [[nodiscard]] int64_t CSpaceCells() const;
  [[nodiscard]] std::vector<int> CSpaceDims() const;

  /// Full joint vector from planning joints: the others take their fixed values (fixed mode) or
  /// `rest` (envelope mode: any value is enclosed).
  [[nodiscard]] std::vector<double> FullConfig(std::span<const double> q_planning) const;
  /// q (full vector) with each planning joint moved to the centre of its C-cell (the cell the
  /// planner's grids put q in: floor((q - min) / step), wrapped on periodic axes, clamped on the
  /// others): the configuration the LUT's C-obstacle of that C-cell was computed at.
  [[nodiscard]] std::vector<double> CellCentreConfig(std::span<const double> q) const;
  /// World-frame shapes of what the LUT projects (PlanningShapes(robot, tools): envelopes
  /// included) at configuration q (full vector).
  [[nodiscard]] std::vector<Shape> PlanningWorldShapes(std::span<const double> q, bool robot = true,
                                                       bool tools = true) const;
  /// World poses of frames 0..n (index k = after joint k). q has one value per joint.
  [[nodiscard]] std::vector<Eigen::Isometry3d> Forward(std::span<const double> q) const;
  /// Pose of the flange (last frame times the flange offset).
  [[nodiscard]] Eigen::Isometry3d Flange(std::span<const double> q) const;

  /// Attaches a tool or grasped object at the flange: its real shapes follow the flange; in
  /// envelope mode an enclosing sphere about the wrist centre is added on the last planning
  /// frame (radius from a sweep of the non-planning joints, plus a margin).
  absl::Status Attach(const Part& part);

  /// The bodies the LUT must project, each in its planning frame 0..N (N = planning_dofs()):
  /// planning bodies, plus envelopes (envelope mode) or the rigidly carried wrist bodies (fixed
  /// mode). `robot` / `tools` select the robot's own bodies and the attached parts.
  [[nodiscard]] std::vector<std::vector<Shape>> PlanningShapes(bool robot, bool tools) const;

  /// World-frame shapes of every real (non-envelope) body at configuration q (full vector).
  [[nodiscard]] std::vector<Shape> WorldShapes(std::span<const double> q) const;

  /// Canonical text of everything that changes the geometry (hash input). Comments and
  /// formatting of the source file do not change it.
  [[nodiscard]] std::string CanonicalText() const;

 private:
  std::string name_;
  Eigen::Isometry3d X_W0_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_NF_ = Eigen::Isometry3d::Identity();  ///< flange in last DH frame
  std::vector<Joint> joints_;
  std::vector<CSpaceAxis> axes_;
  std::vector<Body> bodies_;
  WristMode wrist_mode_ = WristMode::kEnvelope;
  std::vector<double> rest_;  ///< value of each joint when not planned (fixed mode: the fixed one)
  int wrist_center_frame_ = 0;
  Eigen::Vector3d wrist_center_ = Eigen::Vector3d::Zero();
  std::vector<std::string> parts_;
  std::optional<grid::WorkspaceGrid> reference_grid_;
  SafetyData safety_;
};

}  // namespace ilot::robot
