// People from a 2-D LiDAR: leg detection (clusters split at range jumps, leg-width filter,
// leg pairing) and a constant-velocity Kalman tracker with gating, coasting and stable ids;
// the cameras' view of a tracked body (Support) keeps a track whose legs are hidden.
//   LegDetector legs;
//   std::vector<LegDetection> d = legs.Detect(lidar, scan.ranges_m);
//   tracker.Update(stamp_s, d);   // tracker.people() -> confirmed people with ids
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "ilot/perception/types.h"

namespace ilot::perception {

struct LegDetectorParams {
  double jump_m = 0.10;  ///< consecutive points farther apart split a cluster
  int min_points = 3;
  double min_leg_width_m = 0.05;
  double max_leg_width_m = 0.25;
  /// One cluster up to this wide counts as two legs side by side (0 = off: flat boxes of
  /// that width would pass too).
  double max_feet_together_m = 0.0;
  double max_leg_pair_m = 0.55;  ///< two legs at most this far apart form a person
};

/// A person candidate in W (xy). `paired` false = a lone leg (only updates known tracks).
struct LegDetection {
  Eigen::Vector2d position_W = Eigen::Vector2d::Zero();
  bool paired = true;
};

class LegDetector {
 public:
  explicit LegDetector(LegDetectorParams params = {}) : params_(params) {}
  /// `reject(p_W)` may veto a leg (e.g. a background table leg); may be empty.
  std::vector<LegDetection> Detect(
      const PlanarLidar& lidar, std::span<const float> ranges_m,
      const std::function<bool(const Eigen::Vector3d&)>& reject = {}) const;
  /// Leg centres of the last Detect call (for tests and displays).
  const std::vector<Eigen::Vector2d>& last_legs() const { return legs_; }

 private:
  LegDetectorParams params_;
  mutable std::vector<Eigen::Vector2d> legs_;
};

struct TrackerParams {
  double gate_m = 0.6;  ///< max distance prediction-detection for association
  double lone_leg_gate_m = 0.4;
  double new_track_clearance_m = 0.6;  ///< no new track this close to an existing one
  int min_hits = 2;                    ///< detections before a track is published
  int max_coast_frames = 15;           ///< frames without detection before a track is dropped
  double measurement_stddev_m = 0.05;
  double lone_leg_stddev_m = 0.15;
  double accel_stddev_mps2 = 2.0;
  double coast_velocity_decay = 0.85;  ///< per missed frame
  double body_stddev_m = 0.15;         ///< Support(): the centroid of visible body cells
};

/// Not thread-safe; one instance per perception pipeline.
class PeopleTracker {
 public:
  explicit PeopleTracker(TrackerParams params = {}) : params_(params) {}
  void Update(double stamp_s, const std::vector<LegDetection>& detections);
  /// Evidence from the cameras for confirmed track `id` since the last Update: its body cells,
  /// centroid `position_W` (floor plane). Corrects the track (body_stddev_m) and restarts its
  /// coasting count, so a person whose legs are hidden stays tracked while the cameras see
  /// them. Unknown ids are ignored.
  void Support(int id, const Eigen::Vector2d& position_W);
  /// Confirmed tracks (including coasting ones).
  std::vector<TrackedPerson> people() const;

 private:
  struct Track {
    int id;
    Eigen::Vector4d x;  // px, py, vx, vy
    Eigen::Matrix4d P;
    int hits = 1;
    int missed = 0;
  };
  void Correct(Track* t, const Eigen::Vector2d& z, double stddev) const;

  TrackerParams params_;
  std::vector<Track> tracks_;
  int next_id_ = 0;
  double last_stamp_s_ = 0.0;
  bool has_stamp_ = false;
};

}  // namespace ilot::perception
