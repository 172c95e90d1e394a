#include "ilot/perception/people.h"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace ilot::perception {

std::vector<LegDetection> LegDetector::Detect(
    const PlanarLidar& lidar, std::span<const float> ranges_m,
    const std::function<bool(const Eigen::Vector3d&)>& reject) const {
  legs_.clear();
  std::vector<LegDetection> out;
  // Points in L, clusters of consecutive valid points.
  std::vector<Eigen::Vector2d> cluster;
  std::vector<Eigen::Vector2d> wide;  // feet-together clusters (already persons)
  auto flush = [&]() {
    if (static_cast<int>(cluster.size()) >= params_.min_points) {
      const double width = (cluster.back() - cluster.front()).norm();
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& p : cluster) mean += p;
      mean /= static_cast<double>(cluster.size());
      // The visible arc's centroid lies ~0.7 r in front of the leg axis: push it back.
      const Eigen::Vector2d c_L = mean + mean.normalized() * (0.35 * width);
      const Eigen::Vector3d c_W = lidar.X_WL * Eigen::Vector3d(c_L.x(), c_L.y(), 0.0);
      const bool vetoed = reject && reject(c_W);
      if (!vetoed && width >= params_.min_leg_width_m && width <= params_.max_leg_width_m) {
        legs_.push_back(c_W.head<2>());
      } else if (!vetoed && width > params_.max_leg_width_m &&
                 width <= params_.max_feet_together_m) {
        wide.push_back(c_W.head<2>());
      }
    }
    cluster.clear();
  };
  for (std::size_t i = 0; i < ranges_m.size(); ++i) {
    const float r = ranges_m[i];
    if (!(r > 0.0f) || r > static_cast<float>(lidar.max_range_m)) {
      flush();
      continue;
    }
    const double a = lidar.angle_min_rad + static_cast<double>(i) * lidar.angle_increment_rad;
    const double rd = static_cast<double>(r);
    const Eigen::Vector2d p(rd * std::cos(a), rd * std::sin(a));
    if (!cluster.empty() && (p - cluster.back()).norm() > params_.jump_m) flush();
    cluster.push_back(p);
  }
  flush();
  // Pair legs greedily by increasing distance.
  std::vector<std::tuple<double, int, int>> pairs;
  for (int i = 0; i < static_cast<int>(legs_.size()); ++i) {
    for (int j = i + 1; j < static_cast<int>(legs_.size()); ++j) {
      const double d = (legs_[i] - legs_[j]).norm();
      if (d <= params_.max_leg_pair_m) pairs.emplace_back(d, i, j);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> used(legs_.size(), false);
  for (const auto& [d, i, j] : pairs) {
    if (used[i] || used[j]) continue;
    used[i] = used[j] = true;
    out.push_back({0.5 * (legs_[i] + legs_[j]), true});
  }
  for (const auto& w : wide) out.push_back({w, true});
  for (std::size_t i = 0; i < legs_.size(); ++i) {
    if (!used[i]) out.push_back({legs_[i], false});
  }
  return out;
}

void PeopleTracker::Correct(Track* t, const Eigen::Vector2d& z, double stddev) const {
  Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
  H(0, 0) = H(1, 1) = 1.0;
  const Eigen::Matrix2d S =
      H * t->P * H.transpose() + Eigen::Matrix2d::Identity() * stddev * stddev;
  const Eigen::Matrix<double, 4, 2> K = t->P * H.transpose() * S.inverse();
  t->x += K * (z - H * t->x);
  t->P = (Eigen::Matrix4d::Identity() - K * H) * t->P;
}

void PeopleTracker::Update(double stamp_s, const std::vector<LegDetection>& detections) {
  const double dt = has_stamp_ ? std::max(0.0, stamp_s - last_stamp_s_) : 0.0;
  last_stamp_s_ = stamp_s;
  has_stamp_ = true;
  // Predict.
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 2) = F(1, 3) = dt;
  const double q = params_.accel_stddev_mps2 * params_.accel_stddev_mps2;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  Q(0, 0) = Q(1, 1) = q * dt * dt * dt * dt / 4.0;
  Q(2, 2) = Q(3, 3) = q * dt * dt;
  Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = q * dt * dt * dt / 2.0;
  for (Track& t : tracks_) {
    t.x = F * t.x;
    t.P = F * t.P * F.transpose() + Q;
  }
  // Associate paired detections greedily by distance inside the gate.
  std::vector<std::tuple<double, int, int>> cand;
  for (int ti = 0; ti < static_cast<int>(tracks_.size()); ++ti) {
    for (int di = 0; di < static_cast<int>(detections.size()); ++di) {
      const double d = (tracks_[ti].x.head<2>() - detections[di].position_W).norm();
      const double gate = detections[di].paired ? params_.gate_m : params_.lone_leg_gate_m;
      if (d <= gate) cand.emplace_back(d + (detections[di].paired ? 0.0 : 1e3), ti, di);
    }
  }
  std::sort(cand.begin(), cand.end());
  std::vector<bool> track_done(tracks_.size(), false), det_used(detections.size(), false);
  for (const auto& [d, ti, di] : cand) {
    if (track_done[ti] || det_used[di]) continue;
    track_done[ti] = det_used[di] = true;
    Track& t = tracks_[ti];
    Correct(&t, detections[di].position_W,
            detections[di].paired ? params_.measurement_stddev_m : params_.lone_leg_stddev_m);
    ++t.hits;
    t.missed = 0;
  }
  for (std::size_t ti = 0; ti < tracks_.size(); ++ti) {
    if (track_done[ti]) continue;
    Track& t = tracks_[ti];
    ++t.missed;
    t.x.tail<2>() *= params_.coast_velocity_decay;
  }
  // Drop stale tracks: tentative ones at their first miss.
  std::erase_if(tracks_, [&](const Track& t) {
    return t.missed > params_.max_coast_frames || (t.hits < params_.min_hits && t.missed > 0);
  });
  // New tracks from unused paired detections away from existing tracks.
  for (std::size_t di = 0; di < detections.size(); ++di) {
    if (det_used[di] || !detections[di].paired) continue;
    bool clear = true;
    for (const Track& t : tracks_) {
      clear = clear &&
              (t.x.head<2>() - detections[di].position_W).norm() > params_.new_track_clearance_m;
    }
    if (!clear) continue;
    Track t{next_id_++, Eigen::Vector4d::Zero(), Eigen::Matrix4d::Identity(), 1, 0};
    t.x.head<2>() = detections[di].position_W;
    t.P.diagonal() << 0.01, 0.01, 1.0, 1.0;
    tracks_.push_back(t);
  }
}

void PeopleTracker::Support(int id, const Eigen::Vector2d& position_W) {
  for (Track& t : tracks_) {
    if (t.id != id || t.hits < params_.min_hits) continue;
    Correct(&t, position_W, params_.body_stddev_m);
    t.missed = 0;
  }
}

std::vector<TrackedPerson> PeopleTracker::people() const {
  std::vector<TrackedPerson> out;
  for (const Track& t : tracks_) {
    if (t.hits < params_.min_hits) continue;
    out.push_back({t.id, t.x.head<2>(), t.x.tail<2>(), t.missed, 0});
  }
  return out;
}

}  // namespace ilot::perception
