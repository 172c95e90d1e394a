// Plain sensor and geometry types of the perception library (no simulator, no proto).
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

namespace ilot::perception {

/// Semantic label of a grid cell (digest §2).
enum class CellLabel : std::uint8_t {
  kUnknown = 0,
  kFree = 1,
  kRobot = 2,
  kBackground = 3,
  kHuman = 4,
  kObstacle = 5,
};
const char* ToString(CellLabel label);

/// Pinhole depth camera (OpenCV frame: z forward, x right, y down; pixel (i, j) centred at
/// u = i, v = j). Depth images hold z-depth in metres, 0 = no return.
struct PinholeCamera {
  double fx = 525.0, fy = 525.0, cu = 319.5, cv = 239.5;
  int width = 640, height = 480;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  double max_range_m = 6.0;
};

/// 2-D scanner: beam i at angle_min + i * increment about +z_L in the xy plane of L.
struct PlanarLidar {
  Eigen::Isometry3d X_WL = Eigen::Isometry3d::Identity();
  double angle_min_rad = -2.356194490192345;
  double angle_increment_rad = 0.004363323129985824;
  int num_beams = 1081;
  double max_range_m = 8.0;
};

/// A robot bounding volume in W: segment a-b swept by a sphere (a == b is a sphere).
struct Capsule {
  Eigen::Vector3d a_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_W = Eigen::Vector3d::Zero();
  double radius_m = 0.05;
};

/// One depth image of a registered camera (non-owning view).
struct DepthFrame {
  int camera = 0;
  std::span<const float> depth_m;  ///< width * height z-depths, row-major, 0 = no return
  /// Optional CV_8UC3 BGR image registered to the depth image (same size); may be null.
  const cv::Mat* bgr = nullptr;
};

struct LidarFrame {
  int lidar = 0;
  std::span<const float> ranges_m;  ///< num_beams ranges, 0 = no return
};

/// Everything sensed at one instant.
struct FrameInput {
  std::int64_t stamp_ns = 0;
  std::vector<DepthFrame> depth;
  std::vector<LidarFrame> lidar;
  std::vector<Capsule> robot_W;  ///< the robot's bounding volumes at stamp_ns
  /// The robot as its C-space sees it at its current C-cell (optional): the LUT's bodies and
  /// envelopes at the C-cell's centre configuration, each radius already inflated by the cell
  /// circumradius (no robot_margin_m is added). A cell whose base label is unknown and whose
  /// centre lies inside is labelled robot: it is the robot's own shadow, and counting it as a
  /// C-obstacle would put the robot's current C-cell in collision with itself (see
  /// GridParams::robot_margin_m and cspace/label_policy.h). Seen cells keep their label.
  std::vector<Capsule> robot_cspace_W;
};

struct CellChange {
  std::uint32_t cell = 0;
  CellLabel label = CellLabel::kUnknown;
  bool operator==(const CellChange&) const = default;
};

struct TrackedPerson {
  int id = -1;
  Eigen::Vector2d position_W = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_W_mps = Eigen::Vector2d::Zero();
  int missed_frames = 0;  ///< > 0 while coasting without a leg detection
  int human_cells = 0;    ///< cells labelled human for this person in this update
};

/// Result of one update: the label changes since the previous update and the people.
struct GridUpdate {
  std::int64_t stamp_ns = 0;
  std::vector<CellChange> changes;
  std::vector<TrackedPerson> people;
};

}  // namespace ilot::perception
