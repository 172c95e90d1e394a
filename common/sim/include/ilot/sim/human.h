// A person as capsules (legs, torso, arms, head) and scripted behaviours that give a pose
// per time. Deterministic: RandomWander draws its targets from its seed at construction.
//   ilot::sim::WalkWaypoints walk({{3.0, 0.0}, {1.7, 0.0}}, 1.0);
//   ilot::sim::AddHuman(&scene, walk.PoseAt(t_s), /*person_id=*/0, {40, 90, 200});
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "ilot/sim/scene.h"

namespace ilot::sim {

struct HumanPose {
  Eigen::Vector2d position_W = Eigen::Vector2d::Zero();  ///< on the floor, between the feet
  double heading_rad = 0.0;                              ///< facing direction about +z_W
  double right_arm_reach = 0.0;  ///< 0 = arm hanging, 1 = arm horizontal, straight ahead
  double left_arm_reach = 0.0;
  double gait_phase_rad = 0.0;  ///< leg swing phase; 0 = both legs vertical
};

struct BodyDims {
  double leg_radius_m = 0.07;
  double hip_height_m = 0.9;
  double hip_half_width_m = 0.1;
  double step_amplitude_m = 0.25;  ///< foot travel fore/aft at full swing
  double torso_radius_m = 0.16;
  double torso_bottom_m = 0.95;
  double torso_top_m = 1.42;
  double shoulder_height_m = 1.42;
  double shoulder_half_width_m = 0.23;
  double arm_radius_m = 0.05;
  double arm_length_m = 0.65;
  double head_radius_m = 0.11;
  double head_height_m = 1.66;
  double floor_z_m = 0.0;
};

/// Capsules in W in a fixed order: left leg, right leg, torso, left arm, right arm, head
/// (the head is a capsule with a == b).
std::vector<Capsule> HumanBody(const HumanPose& pose, const BodyDims& dims = {});
/// Appends the body to `scene` with label kHuman and object_id = person_id.
void AddHuman(Scene* scene, const HumanPose& pose, int person_id, Rgb colour,
              const BodyDims& dims = {});

class Behaviour {
 public:
  virtual ~Behaviour() = default;
  virtual HumanPose PoseAt(double t_s) const = 0;
};

/// Walks the polyline at constant speed, facing the walking direction; at the end stands
/// still (facing final_heading_rad if given) unless `loop`, which returns to the start.
class WalkWaypoints : public Behaviour {
 public:
  WalkWaypoints(std::vector<Eigen::Vector2d> waypoints_W, double speed_mps, bool loop = false,
                std::optional<double> final_heading_rad = std::nullopt);
  HumanPose PoseAt(double t_s) const override;
  double duration_s() const;

 private:
  std::vector<Eigen::Vector2d> pts_;
  std::vector<double> cum_m_;
  double speed_mps_;
  bool loop_;
  std::optional<double> final_heading_rad_;
};

/// Stands at a spot; every period_s raises the right arm forward for reach_duration_s
/// (smooth up and down), both arms if both_arms.
class StandAndReach : public Behaviour {
 public:
  StandAndReach(Eigen::Vector2d position_W, double heading_rad, double period_s,
                double reach_duration_s, bool both_arms = false);
  HumanPose PoseAt(double t_s) const override;

 private:
  Eigen::Vector2d position_W_;
  double heading_rad_, period_s_, reach_duration_s_;
  bool both_arms_;
};

/// Walks between random targets drawn uniformly inside a simple polygon (segments that
/// leave the polygon are redrawn), looping over num_targets targets.
class RandomWander : public Behaviour {
 public:
  RandomWander(std::vector<Eigen::Vector2d> polygon_W, double speed_mps, std::uint64_t seed,
               int num_targets = 64);
  HumanPose PoseAt(double t_s) const override;
  const std::vector<Eigen::Vector2d>& targets() const { return targets_; }

 private:
  std::vector<Eigen::Vector2d> targets_;
  std::unique_ptr<WalkWaypoints> walk_;
};

/// Runs behaviours one after the other, each for its duration (time restarts at 0 for
/// each); the last one keeps running.
class Sequence : public Behaviour {
 public:
  Sequence& Then(std::unique_ptr<Behaviour> behaviour, double duration_s);
  HumanPose PoseAt(double t_s) const override;

 private:
  std::vector<std::pair<std::unique_ptr<Behaviour>, double>> stages_;
};

/// True when p lies inside the polygon (even-odd rule).
bool InsidePolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);

}  // namespace ilot::sim
