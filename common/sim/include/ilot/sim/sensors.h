// Ray-cast sensors of the cell simulator: ToF depth camera, RGB camera, 2-D LiDAR.
// Camera frame C follows OpenCV: z forward, x right, y down; pixel (i, j) has its centre at
// u = i, v = j, so a point p_C projects to (fx x/z + cu, fy y/z + cv).
//   ilot::sim::DepthCamera cam({.K = {525, 525, 319.5, 239.5, 640, 480}, .X_WC = X_WC});
//   ilot::sim::DepthImage depth = cam.Render(scene);   // advances the seeded noise stream
// Acceleration: every primitive is transformed into the sensor frame once per frame, its
// conservative screen rectangle is computed from its bounding volume, primitives are drawn
// near-to-far and a pixel skips a primitive whose nearest depth is behind the current hit. A
// camera renders a scene's static primitives (Scene::MarkStatic) once and reuses that picture
// while they stay the same, so a frame costs only its moving primitives (people, robot, carts).
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "ilot/sensors/sensor_frame.h"
#include "ilot/sim/scene.h"

namespace ilot::sim {

struct PinholeIntrinsics {
  double fx = 525.0, fy = 525.0, cu = 319.5, cv = 239.5;
  int width = 640, height = 480;
};

/// Camera pose X_WC at `eye` looking at `target` (camera z forward, x = z cross world up, y
/// down in the image); nullopt when target coincides with eye or lies straight above / below.
std::optional<Eigen::Isometry3d> CameraLookAt(const Eigen::Vector3d& eye,
                                              const Eigen::Vector3d& target);

struct DepthCameraConfig {
  PinholeIntrinsics K;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  double max_range_m = 6.0;          ///< Euclidean range beyond which a pixel has no return.
  double noise_stddev_m = 0.005;     ///< Gaussian noise on depth.
  double dropout_probability = 0.0;  ///< Probability that a pixel returns nothing.
  std::uint64_t seed = 1;
};

// The renderers produce the sensor data types of ilot/sensors (what perception consumes).
using sensors::DepthImage;
using sensors::LidarScan;

struct LidarConfig {
  /// Scan plane is the xy plane of L; angle 0 along +x_L, counter-clockwise about +z_L.
  Eigen::Isometry3d X_WL = Eigen::Isometry3d::Identity();
  double angle_min_rad = -2.356194490192345;
  double angle_max_rad = 2.356194490192345;
  double angle_increment_rad = 0.004363323129985824;  // 0.25 deg
  double max_range_m = 8.0;
  double noise_stddev_m = 0.01;
  double dropout_probability = 0.0;
  std::uint64_t seed = 2;
  int num_beams() const;
};

namespace internal {
struct CastCache;
/// A camera's cached render of a scene's static primitives; a copy starts empty (one camera's
/// renders must not run concurrently, different cameras may).
class CastCacheHandle {
 public:
  CastCacheHandle();
  ~CastCacheHandle();
  CastCacheHandle(const CastCacheHandle&);
  CastCacheHandle& operator=(const CastCacheHandle&);
  CastCacheHandle(CastCacheHandle&&) noexcept;
  CastCacheHandle& operator=(CastCacheHandle&&) noexcept;
  CastCache* get() const { return cache_.get(); }

 private:
  std::unique_ptr<CastCache> cache_;
};
}  // namespace internal

/// Fast deterministic generator (splitmix64) with a tabulated standard normal.
class NoiseStream {
 public:
  explicit NoiseStream(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next();
  float Uniform();   ///< [0, 1)
  float Gaussian();  ///< ~N(0, 1), from a 4096-entry table
 private:
  std::uint64_t state_;
};

class DepthCamera {
 public:
  explicit DepthCamera(DepthCameraConfig config);
  /// Noisy depth with dropouts; each call advances the noise stream (deterministic by seed).
  DepthImage Render(const Scene& scene);
  /// Noise-free depth and the index of the primitive seen by each pixel (-1 if none); renders
  /// every primitive (no cache: may run concurrently with Render).
  void RenderTruth(const Scene& scene, DepthImage* depth, std::vector<int>* primitive) const;
  const DepthCameraConfig& config() const { return config_; }

 private:
  void Cast(const Scene& scene, internal::CastCache* cache, DepthImage* depth,
            std::vector<int>* primitive) const;
  DepthCameraConfig config_;
  NoiseStream noise_;
  internal::CastCacheHandle cache_;
};

struct RgbCameraConfig {
  PinholeIntrinsics K;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  double max_range_m = 10.0;
};

class RgbCamera {
 public:
  explicit RgbCamera(RgbCameraConfig config) : config_(std::move(config)) {}
  /// CV_8UC3 BGR image: primitive colour times a head-light Lambert term; black if no hit.
  cv::Mat Render(const Scene& scene);
  const RgbCameraConfig& config() const { return config_; }

 private:
  RgbCameraConfig config_;
  internal::CastCacheHandle cache_;
};

class Lidar {
 public:
  explicit Lidar(LidarConfig config);
  LidarScan Render(const Scene& scene);
  /// Noise-free ranges and the primitive hit by each beam (-1 if none).
  void RenderTruth(const Scene& scene, LidarScan* scan, std::vector<int>* primitive) const;
  const LidarConfig& config() const { return config_; }

 private:
  LidarConfig config_;
  NoiseStream noise_;
};

}  // namespace ilot::sim
