// The analytic C-obstacle of one workspace cell (THESIS-DIGEST.md §3, Algorithm 1): the set of
// C-cells whose representative configuration (the C-cell centre, see CSpaceAxis::Center) puts
// some robot body within the cell's circumscribed radius sqrt(3)a/2 of the cell centre, i.e.
// every C-cell whose robot pose can touch the cube (conservative), as sorted runs of flat
// C-cell indices (row-major, first planning joint outermost).
//
// Recursive over joints: for each fixed value of q1..q_{k-1} the cell centre is moved into frame
// k-1 and the values of q_k for which a body of frame k touches it are solved in closed form
// (rotation about z_{k-1}: the circle swept by the point against discs, stadiums and rectangles;
// translation along z_{k-1}: a line against the body). A body that touches the cell for q_k
// covers every deeper joint at once: one run for the whole sub-tree. Sub-trees whose bodies are
// out of reach of the cell are pruned with a ball bound.
//
//   CellProjector dut(robot, grid, {.robot = true, .parts = true});
//   std::vector<Run> runs; dut.Project(cell, runs);
// Thread-safety: Project is const and reentrant; one projector serves all threads.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "ilot/grid/workspace_grid.h"
#include "ilot/robot/robot_model.h"

namespace ilot::lut {

/// A run of consecutive flat C-cell indices [start, start + length).
struct Run {
  uint32_t start = 0;
  uint32_t length = 0;
  bool operator==(const Run&) const = default;
};

/// Which bodies a LUT projects.
struct BodySelection {
  bool robot = true;  ///< the robot's own bodies (and their envelopes)
  bool parts = true;  ///< attached tools / grasped objects
};

/// Bit set over the cells of one C-space axis (at most 256, see RobotModel limits).
struct AxisMask {
  std::array<uint64_t, 4> w{0, 0, 0, 0};
  void Set(int i) { w[static_cast<size_t>(i >> 6)] |= uint64_t{1} << (i & 63); }
  [[nodiscard]] bool Test(int i) const { return (w[static_cast<size_t>(i >> 6)] >> (i & 63)) & 1U; }
  void SetRange(int lo, int hi);  ///< inclusive, lo <= hi
  AxisMask& operator|=(const AxisMask& o) {
    for (size_t i = 0; i < 4; ++i) w[i] |= o.w[i];
    return *this;
  }
  [[nodiscard]] bool Any() const { return (w[0] | w[1] | w[2] | w[3]) != 0; }
};

class CellProjector {
 public:
  CellProjector(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                BodySelection bodies);

  /// Appends the runs of `cell` (flat workspace index) to `out`, sorted and merged.
  void Project(int64_t cell, std::vector<Run>& out) const;
  /// Same for an arbitrary point (base frame) and inflation radius.
  void ProjectPoint(const Eigen::Vector3d& p0, double radius, std::vector<Run>& out) const;

  /// Mask of axis-`level` cells (level 0-based) for which the shapes of frame level+1 come
  /// within `radius` of point p (in frame `level`, before the joint's motion). Exposed for tests.
  [[nodiscard]] AxisMask SolveLevel(int level, const Eigen::Vector3d& p, double radius) const;
  /// Reference for SolveLevel: exact distance evaluated at every cell centre.
  [[nodiscard]] AxisMask SolveLevelBySampling(int level, const Eigen::Vector3d& p,
                                              double radius) const;

  [[nodiscard]] const grid::WorkspaceGrid& grid() const { return grid_; }
  [[nodiscard]] uint64_t CSpaceCells() const { return ccells_; }

  /// How each shape of a level is solved (for tests and statistics).
  enum class Method {
    kDisc,
    kVerticalCapsule,
    kVerticalCylinder,
    kRadialCapsule,
    kHorizontalCapsule,
    kUprightBox,
    kLineSphere,
    kLineVertical,
    kSampled
  };
  [[nodiscard]] std::vector<Method> Methods(int level) const;

 private:
  struct LevelShape {
    robot::Shape shape;  ///< in frame `level` coordinates before the joint motion
    Method method = Method::kSampled;
    // Precomputed 2-D (x, y) geometry, fixed for the shape:
    double rho_a = 0, phi_a = 0;  ///< polar centre (discs) or first end (capsules)
    double cos_a = 1, sin_a = 0;  ///< of phi_a
    double rho_b = 0, phi_b = 0;  ///< polar second end (capsules)
    double zlo = 0, zhi = 0;      ///< z extent of the axis (vertical) or height (horizontal)
  };
  struct Level {
    robot::JointType type = robot::JointType::kRevolute;
    double offset = 0;  ///< theta (revolute) or d (prismatic) added to q
    robot::CSpaceAxis axis;
    std::vector<LevelShape> shapes;
    // Per axis cell: inverse joint transform (frame level -> frame level+1) at the cell centre.
    std::vector<Eigen::Matrix3d> inv_rot;
    std::vector<Eigen::Vector3d> inv_trans;
    std::vector<double> centers;
    std::vector<double> cos_psi, sin_psi;  ///< of centers + offset
    // Ball (centre on the joint axis, frame `level` coordinates) enclosing every shape of frames
    // > level for every configuration.
    double bound_z = 0;
    double bound_r = -1;  ///< < 0: nothing below
    uint32_t stride = 1;  ///< flat C-index stride of this axis
    // Centre of the next level's ball in this level's coordinates before the joint motion.
    Eigen::Vector3d reach_o = Eigen::Vector3d::Zero();
    double reach_rho = 0, reach_cos = 1, reach_sin = 0;
  };

  void Recurse(int level, const Eigen::Vector3d& p, double radius, uint32_t prefix,
               std::vector<Run>& out) const;
  static void CosMask(const Level& lv, double cb, double sb, double c, AxisMask& m);
  [[nodiscard]] AxisMask ReachMask(int level, const Eigen::Vector3d& p, double radius) const;
  void AngleIntervalToMask(const Level& lv, double q_lo, double q_hi, AxisMask& m) const;
  void ValueIntervalToMask(const Level& lv, double lo, double hi, AxisMask& m) const;

  grid::WorkspaceGrid grid_;
  std::vector<robot::Shape> static_shapes_;  ///< frame 0: collide with every configuration
  std::vector<Level> levels_;
  uint64_t ccells_ = 1;
};

/// Appends run r to out, merging with the last run when adjacent.
inline void AppendRun(std::vector<Run>& out, uint32_t start, uint32_t length) {
  if (!out.empty() && out.back().start + out.back().length == start) {
    out.back().length += length;
  } else {
    out.push_back({start, length});
  }
}

}  // namespace ilot::lut
