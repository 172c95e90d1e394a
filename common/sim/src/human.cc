#include "ilot/sim/human.h"

#include <algorithm>
#include <cmath>

#include "ilot/sim/sensors.h"

namespace ilot::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;
}

std::vector<Capsule> HumanBody(const HumanPose& pose, const BodyDims& d) {
  const Eigen::Vector3d fwd(std::cos(pose.heading_rad), std::sin(pose.heading_rad), 0.0);
  const Eigen::Vector3d left(-fwd.y(), fwd.x(), 0.0);
  const Eigen::Vector3d base(pose.position_W.x(), pose.position_W.y(), d.floor_z_m);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  std::vector<Capsule> out;
  const double swing = std::sin(pose.gait_phase_rad) * d.step_amplitude_m * 0.5;
  for (int side : {+1, -1}) {  // left leg, right leg
    const Eigen::Vector3d hip = base + side * d.hip_half_width_m * left + d.hip_height_m * up;
    const Eigen::Vector3d foot =
        base + side * d.hip_half_width_m * left + (side * swing) * fwd + d.leg_radius_m * up;
    out.push_back({foot, hip, d.leg_radius_m});
  }
  out.push_back({base + d.torso_bottom_m * up, base + d.torso_top_m * up, d.torso_radius_m});
  for (int side : {+1, -1}) {  // left arm, right arm
    const double reach =
        std::clamp(side > 0 ? pose.left_arm_reach : pose.right_arm_reach, 0.0, 1.0);
    const double a = reach * 0.5 * kPi;
    const Eigen::Vector3d shoulder =
        base + side * d.shoulder_half_width_m * left + d.shoulder_height_m * up;
    const Eigen::Vector3d dir = std::sin(a) * fwd - std::cos(a) * up;
    out.push_back({shoulder, shoulder + (d.arm_length_m - d.arm_radius_m) * dir, d.arm_radius_m});
  }
  const Eigen::Vector3d head = base + d.head_height_m * up;
  out.push_back({head, head, d.head_radius_m});
  return out;
}

void AddHuman(Scene* scene, const HumanPose& pose, int person_id, Rgb colour,
              const BodyDims& dims) {
  for (const Capsule& c : HumanBody(pose, dims)) {
    scene->Add({c, Label::kHuman, colour, person_id});
  }
}

WalkWaypoints::WalkWaypoints(std::vector<Eigen::Vector2d> waypoints_W, double speed_mps, bool loop,
                             std::optional<double> final_heading_rad)
    : pts_(std::move(waypoints_W)),
      speed_mps_(speed_mps),
      loop_(loop),
      final_heading_rad_(final_heading_rad) {
  if (pts_.empty()) pts_.push_back(Eigen::Vector2d::Zero());
  if (loop_ && pts_.size() > 1) pts_.push_back(pts_.front());
  cum_m_.push_back(0.0);
  for (std::size_t i = 1; i < pts_.size(); ++i) {
    cum_m_.push_back(cum_m_.back() + (pts_[i] - pts_[i - 1]).norm());
  }
}

double WalkWaypoints::duration_s() const {
  return speed_mps_ > 0 ? cum_m_.back() / speed_mps_ : 0.0;
}

HumanPose WalkWaypoints::PoseAt(double t_s) const {
  HumanPose pose;
  const double total = cum_m_.back();
  double s = std::max(0.0, t_s) * speed_mps_;
  bool walking = true;
  if (loop_ && total > 0) {
    s = std::fmod(s, total);
  } else if (s >= total) {
    s = total;
    walking = false;
  }
  std::size_t seg = 0;
  while (seg + 2 < pts_.size() && cum_m_[seg + 1] < s) ++seg;
  if (pts_.size() == 1) {
    pose.position_W = pts_[0];
    pose.heading_rad = final_heading_rad_.value_or(0.0);
    return pose;
  }
  const Eigen::Vector2d a = pts_[seg], b = pts_[seg + 1];
  const double len = std::max(1e-9, cum_m_[seg + 1] - cum_m_[seg]);
  const double f = std::clamp((s - cum_m_[seg]) / len, 0.0, 1.0);
  pose.position_W = a + f * (b - a);
  pose.heading_rad = std::atan2(b.y() - a.y(), b.x() - a.x());
  if (walking) {
    pose.gait_phase_rad = 2.0 * kPi * s / 1.2;  // one gait cycle per 1.2 m
  } else if (final_heading_rad_) {
    pose.heading_rad = *final_heading_rad_;
  }
  return pose;
}

StandAndReach::StandAndReach(Eigen::Vector2d position_W, double heading_rad, double period_s,
                             double reach_duration_s, bool both_arms)
    : position_W_(std::move(position_W)),
      heading_rad_(heading_rad),
      period_s_(period_s),
      reach_duration_s_(reach_duration_s),
      both_arms_(both_arms) {}

HumanPose StandAndReach::PoseAt(double t_s) const {
  HumanPose pose;
  pose.position_W = position_W_;
  pose.heading_rad = heading_rad_;
  const double phase = period_s_ > 0 ? std::fmod(std::max(0.0, t_s), period_s_) : 0.0;
  double reach = 0.0;
  if (phase < reach_duration_s_ && reach_duration_s_ > 0) {
    reach = std::sin(kPi * phase / reach_duration_s_);  // smooth up and down
  }
  pose.right_arm_reach = reach;
  if (both_arms_) pose.left_arm_reach = reach;
  return pose;
}

bool InsidePolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

RandomWander::RandomWander(std::vector<Eigen::Vector2d> polygon_W, double speed_mps,
                           std::uint64_t seed, int num_targets) {
  NoiseStream rng(seed);
  Eigen::Vector2d lo = polygon_W.front(), hi = polygon_W.front();
  for (const auto& p : polygon_W) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  auto draw = [&]() -> Eigen::Vector2d {
    for (int attempt = 0; attempt < 10000; ++attempt) {
      const Eigen::Vector2d p(lo.x() + (hi.x() - lo.x()) * static_cast<double>(rng.Uniform()),
                              lo.y() + (hi.y() - lo.y()) * static_cast<double>(rng.Uniform()));
      if (InsidePolygon(polygon_W, p)) return p;
    }
    return 0.5 * (lo + hi);
  };
  auto segment_inside = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    for (int k = 1; k < 20; ++k) {
      if (!InsidePolygon(polygon_W, a + (b - a) * (k / 20.0))) return false;
    }
    return true;
  };
  targets_.push_back(draw());
  while (static_cast<int>(targets_.size()) < num_targets) {
    Eigen::Vector2d next = draw();
    for (int attempt = 0; attempt < 100 && !segment_inside(targets_.back(), next); ++attempt) {
      next = draw();
    }
    targets_.push_back(next);
  }
  walk_ = std::make_unique<WalkWaypoints>(targets_, speed_mps, /*loop=*/true);
}

HumanPose RandomWander::PoseAt(double t_s) const { return walk_->PoseAt(t_s); }

Sequence& Sequence::Then(std::unique_ptr<Behaviour> behaviour, double duration_s) {
  stages_.emplace_back(std::move(behaviour), duration_s);
  return *this;
}

HumanPose Sequence::PoseAt(double t_s) const {
  if (stages_.empty()) return {};
  double t = t_s;
  for (std::size_t i = 0; i + 1 < stages_.size(); ++i) {
    if (t < stages_[i].second) return stages_[i].first->PoseAt(t);
    t -= stages_[i].second;
  }
  return stages_.back().first->PoseAt(t);
}

}  // namespace ilot::sim
