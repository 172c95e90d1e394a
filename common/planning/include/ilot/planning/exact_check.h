// Exact collision checks of robot configurations and straight motions for picks next to surfaces
// (issue 14): the C-space grid refuses configurations a few cm from a table because a C-cell is
// judged at its centre against workspace cells inflated by their circumscribed radius, plus the
// planner's delta margin. ExactChecker measures the real thing: the robot's real bodies
// (every non-envelope body that moves, i.e. of frames >= 1, attached tools and grasped parts
// included; the wrist joints that are not planned take the model's rest values or SetWrist's;
// bodies of frame 0 are fixed to the base, nothing planning does changes their distances) against
//   - the occupied and human cells of the current semantic grid, as boxes (runs of consecutive
//     occupied cells along x, within one bucket of kBucketCells^3 cells, are merged into one box:
//     the union is exactly the cells), and
//   - static scene geometry (shapes in the robot base frame 0),
// with FCL primitive distances (robot::ToFcl, the shapes the LUT's brute-force reference uses).
//
//   ExactChecker dut(robot);                       // robot with its tool / part attached
//   dut.SetCells(grid, labels);                    // semantic grid (cspace::Label values)
//   dut.SetStatic(table_shapes_0);
//   double c = dut.Clearance(q);                   // m, 0 in contact
//   SegmentCheck s = dut.CheckJointSegment(qa, qb, 0.02);
//
// Segment bound (conservative, documented): for a straight joint-space segment, any point of a
// body moves by at most sum_k R_k |dq_k| where R_k bounds the distance from joint k's axis to any
// point of the bodies it carries (joint translations and body bounding radii, independent of the
// configuration; 1 for a prismatic joint). The segment is sampled so that between consecutive
// samples no body point moves more than `sample_m`; every point of the motion is then within
// sample_m / 2 of a sampled pose, so the clearance along the whole segment is at least
//   min over samples - sample_m / 2,
// which is what SegmentCheck::min_clearance_m reports (a lower bound, never an estimate).
// A Cartesian segment (the tool point on a straight line, IK at every step) is a chain of joint
// segments checked the same way; its straightness is that of the IK samples (spacing
// cartesian_step_m).
//
// Units: metres, radians. Configurations: planning joints (RobotModel::planning_dofs values) or
// full joint vectors (RobotModel::joints().size() values).
// Thread-safety: const methods are reentrant; Set* must not run concurrently with them.
#pragma once
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/robot/robot_model.h"

namespace ilot::planning {

/// Clearances are exact up to this, m; a larger one is reported as this (a lower bound). Every
/// margin the planners check is far below it; it bounds the cells a query visits.
inline constexpr double kSearchCapM = 0.3;
/// Grid cells per side of the buckets the cells' boxes are kept in (a query visits the buckets
/// within reach of each body; a run of cells is split into boxes at bucket borders).
inline constexpr int kBucketCells = 4;

struct ExactCheckOptions {
  /// No body point moves more than this between two samples of a segment, m (> 0).
  double sample_m = 0.004;
  /// Cartesian segments: spacing of the IK samples along the line, m (> 0).
  double cartesian_step_m = 0.01;
  /// Cartesian segments: an IK sample may not jump more than this from the previous one
  /// (largest joint change, rad): a jump means the IK changed branch, not a straight motion.
  double max_ik_jump_rad = 0.35;
};

struct SegmentCheck {
  bool ok = false;               ///< every pose of the motion is clear by the margin
  double min_clearance_m = 0.0;  ///< lower bound of the clearance along the motion (see above)
  int samples = 0;               ///< poses evaluated
  /// The motion as planning-joint waypoints (joint segments: the two ends; Cartesian: the IK
  /// samples, start first).
  std::vector<Eigen::VectorXd> joints{};
  std::string detail{};  ///< why not ok ("" when ok)
};

class ExactChecker {
 public:
  /// Keeps a reference to `robot` (it must outlive the checker; attach tools / parts before).
  explicit ExactChecker(const robot::RobotModel& robot, ExactCheckOptions options = {});
  ~ExactChecker();
  ExactChecker(ExactChecker&&) noexcept;
  ExactChecker& operator=(ExactChecker&&) noexcept;

  /// Replaces the semantic-grid obstacles: cells whose label is 1 (obstacle) or 2 (human) become
  /// boxes. With `skip_explained`, an obstacle cell whose centre is within half a cell diagonal
  /// (sqrt(3)/2 cell_m) of a static shape (SetStatic, call it first) is left out: the static
  /// geometry is known exactly there, and its cells stand up to a cell above a table top (a pick
  /// 1 cm above it would always "collide" with them). Human cells are never left out.
  /// @returns InvalidArgument when labels.size() != grid.Cells().
  absl::Status SetCells(const grid::WorkspaceGrid& grid, std::span<const uint8_t> labels,
                        bool skip_explained = false);
  /// Replaces the static scene geometry (shapes in the robot base frame 0).
  void SetStatic(std::vector<robot::Shape> shapes_0);
  /// The values the non-planning (wrist) joints take in planning-joint configurations: those of
  /// `full_q` (one value per joint; its planning joints are ignored). Default: the model's rest
  /// values (RobotModel::FullConfig). @returns InvalidArgument on a wrong size or a non-finite
  /// value.
  absl::Status SetWrist(std::span<const double> full_q);
  /// Number of obstacle boxes / shapes currently checked against.
  [[nodiscard]] size_t obstacle_count() const;

  /// Minimum distance between the robot's real bodies at q and every obstacle, m: 0 in contact,
  /// +inf without obstacles; with grid cells, at most kSearchCapM (a larger clearance is
  /// reported as kSearchCapM).
  [[nodiscard]] double Clearance(const Eigen::VectorXd& q) const;
  /// The straight joint-space motion a -> b (joints interpolated linearly, no wrapping),
  /// ok when its clearance bound is >= margin_m.
  [[nodiscard]] SegmentCheck CheckJointSegment(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                               double margin_m) const;
  /// The tool point (robot::ToolPoint) moved on the straight line from its position at `start`
  /// by `displacement_0` (base frame, m), planning joints by IK seeded with the previous sample.
  /// Fails (ok = false, detail) when the IK cannot follow the line or the margin is not kept.
  [[nodiscard]] SegmentCheck CheckCartesianSegment(const Eigen::VectorXd& start,
                                                   const Eigen::Vector3d& displacement_0,
                                                   double margin_m) const;

  /// R_k of the segment bound, per planning joint (m per rad, or 1 for a prismatic joint).
  [[nodiscard]] const std::vector<double>& lipschitz() const;
  /// The bound of the segment a -> b: the largest body point displacement, m.
  [[nodiscard]] double MotionBound(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;
  [[nodiscard]] const ExactCheckOptions& options() const;
  [[nodiscard]] const robot::RobotModel& robot() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ilot::planning
