// Sensor measurements as they leave a sensor driver and enter perception: a depth image, a
// colour image or a planar scan, stamped, tagged with the index of the sensor that took it, and
// bundled with the robot's joint state of the same instant. The cell simulator produces them
// (common/scenario CellSimulator, rendered by common/sim), the rawlog stores them, the perception
// rig and the perception service consume them; none of them owns the type.
//
//   sensors::SensorFrame f{.sensor = 0, .kind = sensors::SensorKind::kTof, .stamp_ns = t};
//   f.depth = {640, 480, std::move(z)};  // z-depth in m, row-major, 0 = no return
//
// Why a library of its own rather than common/perception: perception (algorithms, views over
// borrowed spans) must not be a dependency of the producers, and the producers (the simulator
// today, real drivers later) must not be a dependency of perception. Plain data and cv::Mat
// (OpenCV core) only.
#pragma once
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

namespace ilot::sensors {

enum class SensorKind { kTof, kRgb, kLidar };
/// "tof", "rgb", "lidar" (the scenario files' and the metrics' names).
const char* ToString(SensorKind kind);

/// Depth image: z-depth along the optical axis in metres, row-major, 0 = no return.
struct DepthImage {
  int width = 0, height = 0;
  std::vector<float> depth_m;
  float at(int u, int v) const { return depth_m[static_cast<std::size_t>(v) * width + u]; }
};

/// Planar scan: beam i at angle_min_rad + i * angle_increment_rad, range in m, 0 = no return.
struct LidarScan {
  double angle_min_rad = 0.0;
  double angle_increment_rad = 0.0;
  std::vector<float> ranges_m;
};

/// One sensor measurement. Exactly one of depth / bgr / scan is filled, by kind.
struct SensorFrame {
  int sensor = 0;  ///< index of the sensor in the cell's sensor list (Scenario::sensors)
  SensorKind kind = SensorKind::kTof;
  std::int64_t stamp_ns = 0;
  DepthImage depth;  ///< kTof
  cv::Mat bgr;       ///< kRgb, CV_8UC3
  LidarScan scan;    ///< kLidar
};

struct JointState {
  std::int64_t stamp_ns = 0;
  std::vector<double> q;  ///< full joint vector (rad / m)
};

/// Everything stamped at one instant: an optional joint state and the frames due then.
struct SensorBundle {
  std::int64_t stamp_ns = 0;
  std::optional<JointState> joints;
  std::vector<SensorFrame> frames;
};

}  // namespace ilot::sensors
