#include "ilot/scenario/scenario.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>
#include <type_traits>
#include <variant>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "ilot/robot/robot_yaml.h"
#include "ilot/scenario/scenario_yaml.h"
#include "ilot/util/text_file.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::scenario {
namespace {

using sensors::SensorKind;

constexpr double kDeg = std::numbers::pi / 180.0;

using Reader = util::YamlReader;

absl::StatusOr<sim::Rgb> ReadColour(const Reader& rd, const YAML::Node& parent,
                                    const std::string& field, sim::Rgb fallback) {
  if (!parent["colour"].IsDefined()) return fallback;
  std::vector<double> v;
  ILOT_ASSIGN_OR_RETURN(v, rd.List(parent, "colour", field, 3));
  for (double c : v) {
    if (c < 0 || c > 255)
      return rd.Error(parent["colour"], field + ".colour", "components in 0..255");
  }
  return sim::Rgb{static_cast<std::uint8_t>(v[0]), static_cast<std::uint8_t>(v[1]),
                  static_cast<std::uint8_t>(v[2])};
}

// Physical limits (scenarios/README.md "Limits"): beyond them a value is a typo or an attack and
// would make the renderer, OctoMap or the simulator crash or never finish.
constexpr double kMaxCoordM = 100;  // |x|, |y|, |z| of any point or pose
constexpr double kMinSizeM = 1e-4;  // radii, heights, box sizes
constexpr double kMaxSizeM = 100;
constexpr double kMinRateHz = 0.1;  // sensor rates
constexpr double kMaxRateHz = 200;
constexpr double kMinSpeedMps = 0.01;  // people's speeds
constexpr double kMaxSpeedMps = 5;
constexpr double kMinRangeM = 0.01;  // sensor ranges
constexpr double kMaxRangeM = 100;

Eigen::Matrix3d RpyDeg(const Eigen::Vector3d& rpy_deg) {
  return (Eigen::AngleAxisd(rpy_deg.z() * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy_deg.y() * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy_deg.x() * kDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

absl::StatusOr<Eigen::Isometry3d> ReadPose(const Reader& rd, const YAML::Node& n,
                                           const std::string& field, const std::string& pos_key) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  Eigen::Vector3d xyz, rpy;
  ILOT_ASSIGN_OR_RETURN(
      xyz, rd.Vec3InRange(n, pos_key, field, std::nullopt, -kMaxCoordM, kMaxCoordM, "m"));
  ILOT_ASSIGN_OR_RETURN(
      rpy, rd.Vec3InRange(n, "rpy_deg", field, Eigen::Vector3d::Zero(), -720, 720, "deg"));
  X.translation() = xyz;
  X.linear() = RpyDeg(rpy);
  return X;
}

/// Camera pose from xyz and either rpy_deg or look_at (OpenCV frame: z forward, y down).
absl::StatusOr<Eigen::Isometry3d> ReadCameraPose(const Reader& rd, const YAML::Node& n,
                                                 const std::string& field) {
  if (n["look_at"].IsDefined() && n["rpy_deg"].IsDefined()) {
    return rd.Error(n["look_at"], field + ".look_at", "give either rpy_deg or look_at, not both");
  }
  if (!n["look_at"].IsDefined()) return ReadPose(rd, n, field, "xyz");
  Eigen::Vector3d eye, target;
  ILOT_ASSIGN_OR_RETURN(
      eye, rd.Vec3InRange(n, "xyz", field, std::nullopt, -kMaxCoordM, kMaxCoordM, "m"));
  ILOT_ASSIGN_OR_RETURN(
      target, rd.Vec3InRange(n, "look_at", field, std::nullopt, -kMaxCoordM, kMaxCoordM, "m"));
  const std::optional<Eigen::Isometry3d> X = sim::CameraLookAt(eye, target);
  if (!X) {
    return rd.Error(n["look_at"], field + ".look_at",
                    "target coincides with xyz or lies straight above/below it (use rpy_deg)");
  }
  return *X;
}

absl::StatusOr<Solid> ReadSolid(const Reader& rd, const YAML::Node& n, const std::string& field,
                                sim::Rgb default_colour, bool background = false) {
  if (!n.IsMap()) return rd.Error(n, field, "expected a map with a 'type'");
  std::set<std::string> keys = {"name",   "type",   "center", "size", "rpy_deg",
                                "radius", "height", "a",      "b",    "colour"};
  if (background) keys.insert("robot_body");
  ILOT_RETURN_IF_ERROR(rd.Keys(n, field, keys));
  Solid s;
  if (background) {
    ILOT_ASSIGN_OR_RETURN(s.robot_body, rd.Bool(n, "robot_body", field, false));
  }
  std::string type;
  ILOT_ASSIGN_OR_RETURN(s.name, rd.String(n, "name", field, ""));
  ILOT_ASSIGN_OR_RETURN(type, rd.String(n, "type", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(s.colour, ReadColour(rd, n, field, default_colour));
  if (type == "box") {
    sim::Box b;
    ILOT_ASSIGN_OR_RETURN(b.X_WB, ReadPose(rd, n, field, "center"));
    Eigen::Vector3d size;
    ILOT_ASSIGN_OR_RETURN(size, rd.Vec3(n, "size", field, std::nullopt));
    if ((size.array() <= 0).any()) return rd.Error(n["size"], field + ".size", "sizes must be > 0");
    ILOT_ASSIGN_OR_RETURN(
        size, rd.Vec3InRange(n, "size", field, std::nullopt, kMinSizeM, kMaxSizeM, "m"));
    b.half_extents_m = 0.5 * size;
    s.shape = b;
  } else if (type == "cylinder") {
    sim::Cylinder c;
    ILOT_ASSIGN_OR_RETURN(c.X_WB, ReadPose(rd, n, field, "center"));
    ILOT_ASSIGN_OR_RETURN(c.radius_m, rd.Positive(n, "radius", field, std::nullopt));
    ILOT_ASSIGN_OR_RETURN(c.radius_m,
                          rd.InRange(n, "radius", field, std::nullopt, kMinSizeM, kMaxSizeM, "m"));
    double h = 0;
    ILOT_ASSIGN_OR_RETURN(h, rd.Positive(n, "height", field, std::nullopt));
    ILOT_ASSIGN_OR_RETURN(h,
                          rd.InRange(n, "height", field, std::nullopt, kMinSizeM, kMaxSizeM, "m"));
    c.half_height_m = 0.5 * h;
    s.shape = c;
  } else if (type == "sphere") {
    sim::Sphere sp;
    ILOT_ASSIGN_OR_RETURN(sp.center_W, rd.Vec3InRange(n, "center", field, std::nullopt, -kMaxCoordM,
                                                      kMaxCoordM, "m"));
    ILOT_ASSIGN_OR_RETURN(sp.radius_m, rd.Positive(n, "radius", field, std::nullopt));
    ILOT_ASSIGN_OR_RETURN(sp.radius_m,
                          rd.InRange(n, "radius", field, std::nullopt, kMinSizeM, kMaxSizeM, "m"));
    s.shape = sp;
  } else if (type == "capsule") {
    sim::Capsule c;
    ILOT_ASSIGN_OR_RETURN(
        c.a_W, rd.Vec3InRange(n, "a", field, std::nullopt, -kMaxCoordM, kMaxCoordM, "m"));
    ILOT_ASSIGN_OR_RETURN(
        c.b_W, rd.Vec3InRange(n, "b", field, std::nullopt, -kMaxCoordM, kMaxCoordM, "m"));
    ILOT_ASSIGN_OR_RETURN(c.radius_m, rd.Positive(n, "radius", field, std::nullopt));
    ILOT_ASSIGN_OR_RETURN(c.radius_m,
                          rd.InRange(n, "radius", field, std::nullopt, kMinSizeM, kMaxSizeM, "m"));
    s.shape = c;
  } else {
    return rd.Error(n["type"], field + ".type",
                    absl::StrCat("unknown solid '", type, "' (box, cylinder, sphere, capsule)"));
  }
  return s;
}

absl::StatusOr<std::vector<Solid>> ReadSolids(const Reader& rd, const YAML::Node& parent,
                                              const std::string& key, const std::string& field,
                                              sim::Rgb colour) {
  std::vector<Solid> out;
  const YAML::Node n = parent[key];
  if (!n.IsDefined()) return out;
  if (!n.IsSequence()) return rd.Error(n, field + "." + key, "expected a list of solids");
  for (std::size_t i = 0; i < n.size(); ++i) {
    Solid s;
    ILOT_ASSIGN_OR_RETURN(
        s, ReadSolid(rd, n[i], absl::StrCat(field, key.empty() ? "" : ".", key, "[", i, "]"),
                     colour, key == "background"));
    out.push_back(std::move(s));
  }
  return out;
}

/// Joint values by name (degrees for revolute joints, metres for prismatic ones) over `base`.
absl::StatusOr<std::vector<double>> ReadJointMap(const Reader& rd, const YAML::Node& n,
                                                 const std::string& field,
                                                 const robot::RobotModel& robot,
                                                 std::vector<double> base) {
  if (!n.IsMap()) return rd.Error(n, field, "expected a map {joint: value}");
  const auto& joints = robot.joints();
  for (const auto& kv : n) {
    std::string name;
    ILOT_ASSIGN_OR_RETURN(name, rd.Name(kv.first, field));
    const auto it = std::find_if(joints.begin(), joints.end(),
                                 [&](const robot::Joint& j) { return j.name == name; });
    if (it == joints.end()) {
      std::vector<std::string> names;
      for (const auto& j : joints) names.push_back(j.name);
      return rd.Error(
          kv.first, field + "." + name,
          absl::StrCat("no such joint in ", robot.name(), " (", absl::StrJoin(names, ", "), ")"));
    }
    double v = 0;
    ILOT_ASSIGN_OR_RETURN(v, rd.Number(n, name, field, std::nullopt));
    const bool revolute = it->type == robot::JointType::kRevolute;
    const double q = revolute ? v * kDeg : v;
    if (q < it->min - 1e-9 || q > it->max + 1e-9) {
      return rd.Error(kv.second, field + "." + name,
                      absl::StrFormat("%g %s outside the joint limits [%g, %g]", v,
                                      revolute ? "deg" : "m", revolute ? it->min / kDeg : it->min,
                                      revolute ? it->max / kDeg : it->max));
    }
    base[static_cast<std::size_t>(it - joints.begin())] = q;
  }
  return base;
}

absl::Status ReadIntrinsics(const Reader& rd, const YAML::Node& n, const std::string& field,
                            sim::PinholeIntrinsics* K) {
  ILOT_ASSIGN_OR_RETURN(K->width, rd.Int(n, "width", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(K->height, rd.Int(n, "height", field, std::nullopt));
  if (K->width <= 0 || K->width > 4096)
    return rd.Error(n["width"], field + ".width", "must be in 1..4096");
  if (K->height <= 0 || K->height > 4096)
    return rd.Error(n["height"], field + ".height", "must be in 1..4096");
  ILOT_ASSIGN_OR_RETURN(K->fx, rd.Positive(n, "fx", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(K->fy, rd.Positive(n, "fy", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(K->cu, rd.Number(n, "cu", field, 0.5 * (K->width - 1)));
  ILOT_ASSIGN_OR_RETURN(K->cv, rd.Number(n, "cv", field, 0.5 * (K->height - 1)));
  return absl::OkStatus();
}

absl::Status ReadTof(const Reader& rd, const YAML::Node& n, const std::string& field,
                     std::uint64_t seed, sim::DepthCameraConfig* tof) {
  ILOT_RETURN_IF_ERROR(
      rd.Keys(n, field,
              {"name", "type", "rate_hz", "phase_s", "width", "height", "fx", "fy", "cu", "cv",
               "xyz", "rpy_deg", "look_at", "noise_m", "dropout", "max_range_m"}));
  ILOT_RETURN_IF_ERROR(ReadIntrinsics(rd, n, field, &tof->K));
  ILOT_ASSIGN_OR_RETURN(tof->X_WC, ReadCameraPose(rd, n, field));
  ILOT_ASSIGN_OR_RETURN(tof->noise_stddev_m, rd.Number(n, "noise_m", field, 0.005));
  if (tof->noise_stddev_m < 0) return rd.Error(n["noise_m"], field + ".noise_m", "must be >= 0");
  ILOT_ASSIGN_OR_RETURN(tof->dropout_probability, rd.Fraction(n, "dropout", field, 0.0));
  ILOT_ASSIGN_OR_RETURN(tof->max_range_m,
                        rd.InRange(n, "max_range_m", field, 6.0, kMinRangeM, kMaxRangeM, "m"));
  tof->seed = seed;
  return absl::OkStatus();
}

/// An RGB camera, with its own intrinsics and pose or registered to an earlier ToF camera.
absl::Status ReadRgb(const Reader& rd, const YAML::Node& n, const std::string& field,
                     const std::vector<SensorSpec>& earlier, SensorSpec* s) {
  ILOT_RETURN_IF_ERROR(
      rd.Keys(n, field,
              {"name", "type", "rate_hz", "phase_s", "width", "height", "fx", "fy", "cu", "cv",
               "xyz", "rpy_deg", "look_at", "registered_to", "max_range_m"}));
  if (n["registered_to"].IsDefined()) {
    std::string to;
    ILOT_ASSIGN_OR_RETURN(to, rd.String(n, "registered_to", field, std::nullopt));
    for (std::size_t i = 0; i < earlier.size(); ++i) {
      if (earlier[i].name == to && earlier[i].kind == SensorKind::kTof)
        s->registered_to = static_cast<int>(i);
    }
    if (s->registered_to < 0) {
      return rd.Error(n["registered_to"], field + ".registered_to",
                      absl::StrCat("no ToF sensor named '", to, "' listed before this one"));
    }
    const auto& tof = earlier[static_cast<std::size_t>(s->registered_to)];
    if (tof.rate_hz != s->rate_hz || tof.phase_s != s->phase_s) {
      return rd.Error(n["rate_hz"], field + ".rate_hz",
                      "a registered RGB camera must share its ToF camera's rate and phase");
    }
    s->rgb.K = tof.tof.K;
    s->rgb.X_WC = tof.tof.X_WC;
  } else {
    ILOT_RETURN_IF_ERROR(ReadIntrinsics(rd, n, field, &s->rgb.K));
    ILOT_ASSIGN_OR_RETURN(s->rgb.X_WC, ReadCameraPose(rd, n, field));
  }
  ILOT_ASSIGN_OR_RETURN(s->rgb.max_range_m,
                        rd.InRange(n, "max_range_m", field, 10.0, kMinRangeM, kMaxRangeM, "m"));
  return absl::OkStatus();
}

absl::Status ReadLidar(const Reader& rd, const YAML::Node& n, const std::string& field,
                       std::uint64_t seed, sim::LidarConfig* lidar) {
  ILOT_RETURN_IF_ERROR(
      rd.Keys(n, field,
              {"name", "type", "rate_hz", "phase_s", "xy", "height", "yaw_deg", "angle_min_deg",
               "angle_max_deg", "increment_deg", "max_range_m", "noise_m", "dropout"}));
  Eigen::Vector2d xy;
  double height = 0, yaw = 0, amin = 0, amax = 0, inc = 0;
  ILOT_ASSIGN_OR_RETURN(xy, rd.Vec2(n, "xy", field));
  ILOT_ASSIGN_OR_RETURN(height, rd.Positive(n, "height", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(height,
                        rd.InRange(n, "height", field, std::nullopt, kMinSizeM, kMaxCoordM, "m"));
  ILOT_ASSIGN_OR_RETURN(yaw, rd.Number(n, "yaw_deg", field, 0.0));
  ILOT_ASSIGN_OR_RETURN(amin, rd.Number(n, "angle_min_deg", field, -135.0));
  ILOT_ASSIGN_OR_RETURN(amax, rd.Number(n, "angle_max_deg", field, 135.0));
  ILOT_ASSIGN_OR_RETURN(inc, rd.Positive(n, "increment_deg", field, 0.25));
  if (amax <= amin || amax - amin > 360.0) {
    return rd.Error(n["angle_max_deg"], field + ".angle_max_deg",
                    "need angle_min_deg < angle_max_deg within one turn");
  }
  if ((amax - amin) / inc > 20000)
    return rd.Error(n["increment_deg"], field + ".increment_deg", "too many beams (> 20000)");
  lidar->X_WL = Eigen::Isometry3d::Identity();
  lidar->X_WL.translation() = Eigen::Vector3d(xy.x(), xy.y(), height);
  lidar->X_WL.linear() = Eigen::AngleAxisd(yaw * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  lidar->angle_min_rad = amin * kDeg;
  lidar->angle_max_rad = amax * kDeg;
  lidar->angle_increment_rad = inc * kDeg;
  ILOT_ASSIGN_OR_RETURN(lidar->max_range_m,
                        rd.InRange(n, "max_range_m", field, 8.0, kMinRangeM, kMaxRangeM, "m"));
  ILOT_ASSIGN_OR_RETURN(lidar->noise_stddev_m, rd.Number(n, "noise_m", field, 0.01));
  if (lidar->noise_stddev_m < 0) return rd.Error(n["noise_m"], field + ".noise_m", "must be >= 0");
  ILOT_ASSIGN_OR_RETURN(lidar->dropout_probability, rd.Fraction(n, "dropout", field, 0.0));
  lidar->seed = seed;
  return absl::OkStatus();
}

absl::StatusOr<SensorSpec> ReadSensor(const Reader& rd, const YAML::Node& n,
                                      const std::string& field,
                                      const std::vector<SensorSpec>& earlier, std::uint64_t seed) {
  if (!n.IsMap()) return rd.Error(n, field, "expected a map with a 'type'");
  SensorSpec s;
  std::string type;
  ILOT_ASSIGN_OR_RETURN(s.name, rd.String(n, "name", field, std::nullopt));
  for (const auto& e : earlier) {
    if (e.name == s.name) return rd.Error(n["name"], field + ".name", "duplicate sensor name");
  }
  ILOT_ASSIGN_OR_RETURN(type, rd.String(n, "type", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(s.rate_hz, rd.Positive(n, "rate_hz", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(
      s.rate_hz, rd.InRange(n, "rate_hz", field, std::nullopt, kMinRateHz, kMaxRateHz, "Hz"));
  ILOT_ASSIGN_OR_RETURN(s.phase_s, rd.Number(n, "phase_s", field, 0.0));
  if (s.phase_s < 0) return rd.Error(n["phase_s"], field + ".phase_s", "must be >= 0");
  if (type == "tof") {
    s.kind = SensorKind::kTof;
    ILOT_RETURN_IF_ERROR(ReadTof(rd, n, field, seed, &s.tof));
  } else if (type == "rgb") {
    s.kind = SensorKind::kRgb;
    ILOT_RETURN_IF_ERROR(ReadRgb(rd, n, field, earlier, &s));
  } else if (type == "lidar") {
    s.kind = SensorKind::kLidar;
    ILOT_RETURN_IF_ERROR(ReadLidar(rd, n, field, seed, &s.lidar));
  } else {
    return rd.Error(n["type"], field + ".type",
                    absl::StrCat("unknown sensor type '", type, "' (tof, rgb, lidar)"));
  }
  return s;
}

absl::StatusOr<BehaviourStep> ReadStep(const Reader& rd, const YAML::Node& n,
                                       const std::string& field, const Scenario& sc,
                                       std::uint64_t seed) {
  if (!n.IsMap()) return rd.Error(n, field, "expected a map with a 'type'");
  BehaviourStep st;
  std::string type;
  ILOT_ASSIGN_OR_RETURN(type, rd.String(n, "type", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(st.duration_s, rd.Number(n, "duration_s", field, 0.0));
  if (st.duration_s < 0) return rd.Error(n["duration_s"], field + ".duration_s", "must be >= 0");
  if (type == "walk") {
    st.type = BehaviourStep::Type::kWalk;
    ILOT_RETURN_IF_ERROR(rd.Keys(
        n, field, {"type", "duration_s", "waypoints", "speed", "loop", "final_heading_deg"}));
    ILOT_ASSIGN_OR_RETURN(st.waypoints_W, rd.Polyline(n, "waypoints", field, 1));
    ILOT_ASSIGN_OR_RETURN(st.speed_mps,
                          rd.InRange(n, "speed", field, 1.0, kMinSpeedMps, kMaxSpeedMps, "m/s"));
    ILOT_ASSIGN_OR_RETURN(st.loop, rd.Bool(n, "loop", field, false));
    if (n["final_heading_deg"].IsDefined()) {
      double h = 0;
      ILOT_ASSIGN_OR_RETURN(h, rd.Number(n, "final_heading_deg", field, std::nullopt));
      st.final_heading_rad = h * kDeg;
    }
  } else if (type == "reach") {
    st.type = BehaviourStep::Type::kStandAndReach;
    ILOT_RETURN_IF_ERROR(rd.Keys(n, field,
                                 {"type", "duration_s", "position", "heading_deg", "period_s",
                                  "reach_s", "reach_max", "both_arms"}));
    double h = 0;
    ILOT_ASSIGN_OR_RETURN(st.position_W, rd.Vec2(n, "position", field));
    ILOT_ASSIGN_OR_RETURN(h, rd.Number(n, "heading_deg", field, std::nullopt));
    st.heading_rad = h * kDeg;
    ILOT_ASSIGN_OR_RETURN(st.period_s, rd.Positive(n, "period_s", field, 3.0));
    ILOT_ASSIGN_OR_RETURN(st.reach_s, rd.Positive(n, "reach_s", field, 1.5));
    if (st.reach_s > st.period_s)
      return rd.Error(n["reach_s"], field + ".reach_s", "must be <= period_s");
    ILOT_ASSIGN_OR_RETURN(st.reach_max, rd.Fraction(n, "reach_max", field, 1.0));
    ILOT_ASSIGN_OR_RETURN(st.both_arms, rd.Bool(n, "both_arms", field, false));
  } else if (type == "wander") {
    st.type = BehaviourStep::Type::kWander;
    ILOT_RETURN_IF_ERROR(rd.Keys(n, field, {"type", "duration_s", "zone", "speed", "seed"}));
    std::string zone;
    ILOT_ASSIGN_OR_RETURN(zone, rd.String(n, "zone", field, std::nullopt));
    const int z = sc.FindZone(zone);
    if (z < 0)
      return rd.Error(n["zone"], field + ".zone", absl::StrCat("no zone named '", zone, "'"));
    st.polygon_W = sc.zones[static_cast<std::size_t>(z)].polygon_W;
    ILOT_ASSIGN_OR_RETURN(st.speed_mps,
                          rd.InRange(n, "speed", field, 1.0, kMinSpeedMps, kMaxSpeedMps, "m/s"));
    int s = 0;
    ILOT_ASSIGN_OR_RETURN(s, rd.Int(n, "seed", field, 0));
    st.seed = seed * 1000003u + static_cast<std::uint64_t>(s);
  } else {
    return rd.Error(n["type"], field + ".type",
                    absl::StrCat("unknown behaviour '", type, "' (walk, reach, wander)"));
  }
  return st;
}

absl::StatusOr<sim::BodyDims> ReadBody(const Reader& rd, const YAML::Node& n,
                                       const std::string& field) {
  sim::BodyDims d;
  if (!n.IsDefined()) return d;
  ILOT_RETURN_IF_ERROR(rd.Keys(n, field,
                               {"scale", "arm_length_m", "arm_radius_m", "torso_radius_m",
                                "leg_radius_m", "shoulder_height_m"}));
  double scale = 1.0;
  ILOT_ASSIGN_OR_RETURN(scale, rd.Positive(n, "scale", field, 1.0));
  if (scale < 0.5 || scale > 1.5)
    return rd.Error(n["scale"], field + ".scale", "must be in [0.5, 1.5]");
  for (double* v : {&d.leg_radius_m, &d.hip_height_m, &d.hip_half_width_m, &d.step_amplitude_m,
                    &d.torso_radius_m, &d.torso_bottom_m, &d.torso_top_m, &d.shoulder_height_m,
                    &d.shoulder_half_width_m, &d.arm_radius_m, &d.arm_length_m, &d.head_radius_m,
                    &d.head_height_m}) {
    *v *= scale;
  }
  ILOT_ASSIGN_OR_RETURN(d.arm_length_m, rd.Positive(n, "arm_length_m", field, d.arm_length_m));
  ILOT_ASSIGN_OR_RETURN(d.arm_radius_m, rd.Positive(n, "arm_radius_m", field, d.arm_radius_m));
  ILOT_ASSIGN_OR_RETURN(d.torso_radius_m,
                        rd.Positive(n, "torso_radius_m", field, d.torso_radius_m));
  ILOT_ASSIGN_OR_RETURN(d.leg_radius_m, rd.Positive(n, "leg_radius_m", field, d.leg_radius_m));
  ILOT_ASSIGN_OR_RETURN(d.shoulder_height_m,
                        rd.Positive(n, "shoulder_height_m", field, d.shoulder_height_m));
  return d;
}

/// StandAndReach whose arm elevation is scaled by reach_max (0.5: 45 degrees down, over a table).
class ScaledReach : public sim::Behaviour {
 public:
  ScaledReach(const BehaviourStep& s)
      : inner_(s.position_W, s.heading_rad, s.period_s, s.reach_s, s.both_arms), k_(s.reach_max) {}
  sim::HumanPose PoseAt(double t_s) const override {
    sim::HumanPose p = inner_.PoseAt(t_s);
    p.left_arm_reach *= k_;
    p.right_arm_reach *= k_;
    return p;
  }

 private:
  sim::StandAndReach inner_;
  double k_;
};

std::unique_ptr<sim::Behaviour> MakeStep(const BehaviourStep& s, double* natural_duration_s) {
  *natural_duration_s = 0.0;
  switch (s.type) {
    case BehaviourStep::Type::kWalk: {
      auto w = std::make_unique<sim::WalkWaypoints>(s.waypoints_W, s.speed_mps, s.loop,
                                                    s.final_heading_rad);
      *natural_duration_s = w->duration_s();
      return w;
    }
    case BehaviourStep::Type::kStandAndReach:
      return std::make_unique<ScaledReach>(s);
    case BehaviourStep::Type::kWander:
      return std::make_unique<sim::RandomWander>(s.polygon_W, s.speed_mps, s.seed);
  }
  return nullptr;
}

}  // namespace

const char* ToString(ZoneKind kind) {
  switch (kind) {
    case ZoneKind::kRobotOnly:
      return "robot_only";
    case ZoneKind::kCollaborative:
      return "collaborative";
    case ZoneKind::kHumanOnly:
      return "human_only";
  }
  return "?";
}

std::optional<Eigen::Isometry3d> Movable::PoseAt(double t_s) const {
  if (schedule.empty()) return std::nullopt;
  std::size_t k = 0;
  while (k + 1 < schedule.size() && schedule[k + 1].t_s <= t_s) ++k;
  const MovableKey& a = schedule[k];
  if (!a.present) return std::nullopt;
  Eigen::Vector2d xy = a.xy_W;
  double yaw = a.yaw_rad;
  if (k + 1 < schedule.size() && schedule[k + 1].present && t_s > a.t_s) {
    const MovableKey& b = schedule[k + 1];
    const double f = std::clamp((t_s - a.t_s) / std::max(1e-9, b.t_s - a.t_s), 0.0, 1.0);
    xy = a.xy_W + f * (b.xy_W - a.xy_W);
    yaw = a.yaw_rad + f * (b.yaw_rad - a.yaw_rad);
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(xy.x(), xy.y(), 0.0);
  X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return X;
}

bool Zone::Contains(const Eigen::Vector3d& p_W) const {
  return p_W.z() >= z_min_m && p_W.z() <= z_max_m && sim::InsidePolygon(polygon_W, p_W.head<2>());
}

std::unique_ptr<sim::Behaviour> Person::MakeBehaviour() const {
  auto seq = std::make_unique<sim::Sequence>();
  for (std::size_t i = 0; i < script.size(); ++i) {
    double natural = 0.0;
    auto b = MakeStep(script[i], &natural);
    const double d = script[i].duration_s > 0 ? script[i].duration_s : natural;
    seq->Then(std::move(b), i + 1 == script.size() ? 1e18 : d);
  }
  return seq;
}

sim::Scene Scenario::StaticScene() const {
  sim::Scene scene;
  for (const Solid& s : background) scene.Add({s.shape, sim::Label::kBackground, s.colour, -1});
  for (const Solid& s : obstacles) scene.Add({s.shape, sim::Label::kObstacle, s.colour, -1});
  return scene;
}

std::vector<robot::Shape> Scenario::StaticShapes0() const {
  const Eigen::Isometry3d X_0W = X_W0().inverse();
  std::vector<robot::Shape> out;
  auto add = [&](const sim::Shape& shape) {
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          if constexpr (std::is_same_v<T, sim::Box>) {
            const Eigen::Isometry3d X = X_0W * s.X_WB;
            out.push_back(robot::Shape::Box(X.translation(), s.half_extents_m, X.linear()));
          } else if constexpr (std::is_same_v<T, sim::Cylinder>) {
            const Eigen::Isometry3d X = X_0W * s.X_WB;
            const Eigen::Vector3d h = X.linear().col(2) * s.half_height_m;
            out.push_back(
                robot::Shape::Cylinder(X.translation() - h, X.translation() + h, s.radius_m));
          } else if constexpr (std::is_same_v<T, sim::Sphere>) {
            out.push_back(robot::Shape::Sphere(X_0W * s.center_W, s.radius_m));
          } else {
            out.push_back(robot::Shape::Capsule(X_0W * s.a_W, X_0W * s.b_W, s.radius_m));
          }
        },
        shape);
  };
  for (const Solid& s : background) add(s.shape);
  for (const Solid& s : obstacles) add(s.shape);
  return out;
}

std::vector<robot::Shape> Scenario::RobotShapesW(std::span<const double> q) const {
  std::vector<robot::Shape> out = robot.WorldShapes(q);
  for (auto& s : out) s = s.Transformed(X_W_R);
  return out;
}

std::vector<robot::Shape> Scenario::RobotShapes0(std::span<const double> q) const {
  std::vector<robot::Shape> out = robot.WorldShapes(q);
  const Eigen::Isometry3d X_0R = robot.X_W0().inverse();
  for (auto& s : out) s = s.Transformed(X_0R);
  return out;
}

const char* ToString(StationKind kind) {
  switch (kind) {
    case StationKind::kVia:
      return "via";
    case StationKind::kPick:
      return "pick";
    case StationKind::kPlace:
      return "place";
  }
  return "via";
}

std::optional<Eigen::Vector3d> Station::ApproachDirection0(const robot::RobotModel& robot) const {
  if (!approach) return std::nullopt;
  if (approach->frame == StationApproach::Frame::kBase) return approach->direction;
  const Eigen::Matrix3d R_0F = robot.X_W0().linear().transpose() * robot.Flange(q).linear();
  return (R_0F * approach->direction).normalized();
}

int Scenario::FindStation(const std::string& station) const {
  for (std::size_t i = 0; i < stations.size(); ++i) {
    if (stations[i].name == station) return static_cast<int>(i);
  }
  return -1;
}

int Scenario::FindZone(const std::string& zone) const {
  for (std::size_t i = 0; i < zones.size(); ++i) {
    if (zones[i].name == zone) return static_cast<int>(i);
  }
  return -1;
}

namespace yaml {

absl::Status ReadRobot(const Reader& rd, const YAML::Node& root,
                       std::optional<std::string> robot_text, Scenario* sc) {
  const YAML::Node rn = root["robot"];
  if (!rn.IsDefined()) return rd.Error(root, "robot", "required field is missing");
  ILOT_RETURN_IF_ERROR(rd.Keys(rn, "robot", {"model", "base", "initial", "cycle"}));
  std::string model;
  ILOT_ASSIGN_OR_RETURN(model, rd.String(rn, "model", "robot", std::nullopt));
  std::filesystem::path mp(model);
  if (mp.is_relative()) mp = std::filesystem::path(rd.source()).parent_path() / mp;
  sc->robot_path = mp.lexically_normal().string();
  if (robot_text) {
    sc->robot_text = *robot_text;
  } else {
    absl::StatusOr<std::string> text = util::ReadTextFile(sc->robot_path);
    if (!text.ok()) {
      return rd.Error(rn["model"], "robot.model",
                      absl::StrCat("cannot open ", text.status().message()));
    }
    sc->robot_text = *std::move(text);
  }
  absl::StatusOr<robot::RobotModel> robot =
      robot::RobotModel::Parse(sc->robot_text, sc->robot_path);
  if (!robot.ok())
    return rd.Error(rn["model"], "robot.model", std::string(robot.status().message()));
  sc->robot = *std::move(robot);
  if (rn["base"].IsDefined()) {
    ILOT_RETURN_IF_ERROR(rd.Keys(rn["base"], "robot.base", {"xyz", "rpy_deg"}));
    ILOT_ASSIGN_OR_RETURN(sc->X_W_R, ReadPose(rd, rn["base"], "robot.base", "xyz"));
  }
  sc->q_initial.assign(sc->robot.joints().size(), 0.0);
  for (std::size_t j = 0; j < sc->q_initial.size(); ++j) {
    const auto& jt = sc->robot.joints()[j];
    sc->q_initial[j] = std::clamp(0.0, jt.min, jt.max);
  }
  if (rn["initial"].IsDefined()) {
    ILOT_ASSIGN_OR_RETURN(
        sc->q_initial, ReadJointMap(rd, rn["initial"], "robot.initial", sc->robot, sc->q_initial));
  }
  return absl::OkStatus();
}

absl::StatusOr<grid::WorkspaceGrid> ReadGrid(const Reader& rd, const YAML::Node& root,
                                             const robot::RobotModel& robot,
                                             const Eigen::Isometry3d& X_W0) {
  const YAML::Node g = root["grid"];
  if (!g.IsDefined()) {
    if (robot.reference_grid().has_value()) return *robot.reference_grid();
    // The thesis grid about the base, from the floor up (base z axis vertical).
    return grid::WorkspaceGrid::Thesis(Eigen::Vector3d(-1.0125, -1.0125, -X_W0.translation().z()));
  }
  ILOT_RETURN_IF_ERROR(rd.Keys(g, "grid", {"origin", "cell", "dims", "frame"}));
  std::string frame;
  ILOT_ASSIGN_OR_RETURN(frame, rd.String(g, "frame", "grid", "cell"));
  if (frame != "base" && frame != "cell") {
    return rd.Error(g["frame"], "grid.frame",
                    absl::StrCat("unknown frame '", frame, "' (base, cell)"));
  }
  grid::WorkspaceGrid wg;
  ILOT_ASSIGN_OR_RETURN(wg, robot::yaml::ReadWorkspaceGrid(rd, g, "grid"));
  if (frame == "cell") {
    if (!X_W0.linear().isIdentity(1e-9)) {
      return rd.Error(g, "grid",
                      "the grid is axis-aligned in the robot base frame and this base is rotated: "
                      "give `frame: base` and the origin in the base frame (or omit the grid for "
                      "the robot's reference_grid)");
    }
    wg.origin_0 -= X_W0.translation();
  }
  return wg;
}

absl::StatusOr<Movable> ReadMovable(const Reader& rd, const YAML::Node& n, const std::string& f) {
  ILOT_RETURN_IF_ERROR(rd.Keys(n, f, {"name", "solids", "schedule"}));
  Movable m;
  ILOT_ASSIGN_OR_RETURN(m.name, rd.String(n, "name", f, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(m.solids, ReadSolids(rd, n, "solids", f, {60, 140, 200}));
  if (m.solids.empty()) return rd.Error(n, f + ".solids", "at least one solid is required");
  const YAML::Node sch = n["schedule"];
  if (!sch.IsSequence() || sch.size() == 0) {
    return rd.Error(sch.IsDefined() ? sch : n, f + ".schedule",
                    "expected a non-empty list of keys");
  }
  for (std::size_t k = 0; k < sch.size(); ++k) {
    const std::string fk = absl::StrCat(f, ".schedule[", k, "]");
    ILOT_RETURN_IF_ERROR(rd.Keys(sch[k], fk, {"t_s", "xy", "yaw_deg", "present"}));
    MovableKey key;
    double yaw = 0;
    ILOT_ASSIGN_OR_RETURN(key.t_s, rd.Number(sch[k], "t_s", fk, std::nullopt));
    ILOT_ASSIGN_OR_RETURN(key.xy_W, rd.Vec2(sch[k], "xy", fk));
    ILOT_ASSIGN_OR_RETURN(yaw, rd.Number(sch[k], "yaw_deg", fk, 0.0));
    key.yaw_rad = yaw * kDeg;
    ILOT_ASSIGN_OR_RETURN(key.present, rd.Bool(sch[k], "present", fk, true));
    if (!m.schedule.empty() && key.t_s <= m.schedule.back().t_s) {
      return rd.Error(sch[k]["t_s"], fk + ".t_s", "schedule times must increase");
    }
    m.schedule.push_back(key);
  }
  return m;
}

absl::StatusOr<Zone> ReadZone(const Reader& rd, const YAML::Node& n, const std::string& f) {
  ILOT_RETURN_IF_ERROR(rd.Keys(n, f, {"name", "kind", "polygon", "z"}));
  Zone z;
  std::string kind;
  ILOT_ASSIGN_OR_RETURN(z.name, rd.String(n, "name", f, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(kind, rd.String(n, "kind", f, std::nullopt));
  if (kind == "robot_only") {
    z.kind = ZoneKind::kRobotOnly;
  } else if (kind == "collaborative") {
    z.kind = ZoneKind::kCollaborative;
  } else if (kind == "human_only") {
    z.kind = ZoneKind::kHumanOnly;
  } else {
    return rd.Error(
        n["kind"], f + ".kind",
        absl::StrCat("unknown zone kind '", kind, "' (robot_only, collaborative, human_only)"));
  }
  ILOT_ASSIGN_OR_RETURN(z.polygon_W, rd.Polyline(n, "polygon", f, 3));
  if (n["z"].IsDefined()) {
    std::vector<double> zr;
    ILOT_ASSIGN_OR_RETURN(zr, rd.List(n, "z", f, 2));
    if (zr[1] <= zr[0]) return rd.Error(n["z"], f + ".z", "need [z_min, z_max] with z_min < z_max");
    z.z_min_m = zr[0];
    z.z_max_m = zr[1];
  }
  return z;
}

absl::StatusOr<Station> ReadStation(const Reader& rd, const YAML::Node& n, const std::string& f,
                                    const Scenario& sc) {
  ILOT_RETURN_IF_ERROR(rd.Keys(n, f, {"name", "joints", "kind", "approach"}));
  Station s;
  ILOT_ASSIGN_OR_RETURN(s.name, rd.String(n, "name", f, std::nullopt));
  if (sc.FindStation(s.name) >= 0)
    return rd.Error(n["name"], f + ".name", "duplicate station name");
  if (!n["joints"].IsDefined()) return rd.Error(n, f + ".joints", "required field is missing");
  ILOT_ASSIGN_OR_RETURN(s.q, ReadJointMap(rd, n["joints"], f + ".joints", sc.robot, sc.q_initial));
  std::string kind;
  ILOT_ASSIGN_OR_RETURN(kind, rd.String(n, "kind", f, "via"));
  if (kind == "via") {
    s.kind = StationKind::kVia;
  } else if (kind == "pick") {
    s.kind = StationKind::kPick;
  } else if (kind == "place") {
    s.kind = StationKind::kPlace;
  } else {
    return rd.Error(n["kind"], f + ".kind", "expected pick, place or via");
  }
  const YAML::Node ap = Reader::Child(n, "approach");
  if (ap.IsDefined()) {
    const std::string fa = f + ".approach";
    if (!ap.IsMap()) return rd.Error(ap, fa, "expected {direction: [x, y, z], distance_m: d}");
    ILOT_RETURN_IF_ERROR(rd.Keys(ap, fa, {"direction", "distance_m", "frame"}));
    StationApproach a;
    ILOT_ASSIGN_OR_RETURN(a.direction,
                          rd.Vec3InRange(ap, "direction", fa, std::nullopt, -1e3, 1e3, ""));
    const double norm = a.direction.norm();
    if (!(norm > 1e-6)) return rd.Error(ap["direction"], fa + ".direction", "must not be zero");
    a.direction /= norm;
    ILOT_ASSIGN_OR_RETURN(a.distance_m, rd.Positive(ap, "distance_m", fa, std::nullopt));
    if (a.distance_m > kMaxApproachM) {
      return rd.Error(ap["distance_m"], fa + ".distance_m",
                      absl::StrFormat("%g m is more than %g m", a.distance_m, kMaxApproachM));
    }
    std::string frame;
    ILOT_ASSIGN_OR_RETURN(frame, rd.String(ap, "frame", fa, "base"));
    if (frame == "base") {
      a.frame = StationApproach::Frame::kBase;
    } else if (frame == "tool") {
      a.frame = StationApproach::Frame::kTool;
    } else {
      return rd.Error(ap["frame"], fa + ".frame", "expected base or tool");
    }
    s.approach = a;
  }
  return s;
}

absl::StatusOr<std::optional<RobotCycle>> ReadCycle(const Reader& rd, const YAML::Node& root,
                                                    const Scenario& sc) {
  const YAML::Node cy = Reader::Child(root["robot"], "cycle");
  if (!cy.IsDefined()) return std::nullopt;
  ILOT_RETURN_IF_ERROR(rd.Keys(cy, "robot.cycle", {"stations", "move_s", "dwell_s"}));
  RobotCycle c;
  const YAML::Node names = cy["stations"];
  if (!names.IsSequence() || names.size() < 2) {
    return rd.Error(names.IsDefined() ? names : cy, "robot.cycle.stations",
                    "expected a list of >= 2 station names");
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string f = absl::StrCat("robot.cycle.stations[", i, "]");
    std::string name;
    ILOT_ASSIGN_OR_RETURN(name, rd.Name(names[i], f));
    const int k = sc.FindStation(name);
    if (k < 0) return rd.Error(names[i], f, absl::StrCat("no station named '", name, "'"));
    c.stations.push_back(k);
  }
  ILOT_ASSIGN_OR_RETURN(c.move_s, rd.Positive(cy, "move_s", "robot.cycle", 2.0));
  ILOT_ASSIGN_OR_RETURN(c.dwell_s, rd.Number(cy, "dwell_s", "robot.cycle", 1.0));
  if (c.dwell_s < 0) return rd.Error(cy["dwell_s"], "robot.cycle.dwell_s", "must be >= 0");
  return c;
}

absl::StatusOr<Person> ReadPerson(const Reader& rd, const YAML::Node& n, const std::string& f,
                                  const Scenario& sc, std::uint64_t seed) {
  ILOT_RETURN_IF_ERROR(rd.Keys(n, f, {"name", "colour", "body", "script"}));
  Person p;
  ILOT_ASSIGN_OR_RETURN(p.name, rd.String(n, "name", f, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(p.colour, ReadColour(rd, n, f, {60, 90, 200}));
  ILOT_ASSIGN_OR_RETURN(p.body, ReadBody(rd, n["body"], f + ".body"));
  const YAML::Node script = n["script"];
  if (!script.IsSequence() || script.size() == 0) {
    return rd.Error(script.IsDefined() ? script : n, f + ".script",
                    "expected a non-empty list of steps");
  }
  for (std::size_t k = 0; k < script.size(); ++k) {
    BehaviourStep step;
    ILOT_ASSIGN_OR_RETURN(step,
                          ReadStep(rd, script[k], absl::StrCat(f, ".script[", k, "]"), sc, seed));
    p.script.push_back(std::move(step));
  }
  return p;
}

}  // namespace yaml

namespace {

/// Reads the list root[key] item by item with read(node, "key[i]", i), appending to *out.
template <class T, class ReadItem>
absl::Status ReadList(const Reader& rd, const YAML::Node& root, const std::string& key,
                      std::vector<T>* out, ReadItem&& read) {
  const YAML::Node list = root[key];
  if (!list.IsDefined()) return absl::OkStatus();
  if (!list.IsSequence()) return rd.Error(list, key, "expected a list");
  for (std::size_t i = 0; i < list.size(); ++i) {
    T item;
    ILOT_ASSIGN_OR_RETURN(item, read(list[i], absl::StrCat(key, "[", i, "]"), i));
    out->push_back(std::move(item));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Scenario> Scenario::Load(const std::string& path) {
  std::string text;
  ILOT_ASSIGN_OR_RETURN(text, util::ReadTextFile(path));
  return Parse(text, path);
}

absl::StatusOr<Scenario> Scenario::Parse(const std::string& yaml_text, const std::string& source,
                                         std::optional<std::string> robot_text) {
  return util::ReadYaml<Scenario>(
      yaml_text, source, [&](const Reader& rd, const YAML::Node& root) -> absl::StatusOr<Scenario> {
        ILOT_RETURN_IF_ERROR(
            rd.Keys(root, "(top)",
                    {"name", "description", "seed", "robot", "grid", "background", "obstacles",
                     "movables", "zones", "stations", "sensors", "people", "safety"}));
        Scenario sc;
        sc.source = source;
        sc.yaml_text = yaml_text;
        ILOT_ASSIGN_OR_RETURN(sc.name, rd.String(root, "name", "(top)", std::nullopt));
        int seed = 1;
        ILOT_ASSIGN_OR_RETURN(seed, rd.Int(root, "seed", "(top)", 1));
        if (seed < 0) return rd.Error(root["seed"], "seed", "must be >= 0");
        sc.seed = static_cast<std::uint64_t>(seed);
        ILOT_RETURN_IF_ERROR(yaml::ReadRobot(rd, root, robot_text, &sc));
        ILOT_ASSIGN_OR_RETURN(sc.grid, yaml::ReadGrid(rd, root, sc.robot, sc.X_W0()));
        ILOT_ASSIGN_OR_RETURN(sc.background,
                              ReadSolids(rd, root, "background", "", {130, 130, 130}));
        ILOT_ASSIGN_OR_RETURN(sc.obstacles, ReadSolids(rd, root, "obstacles", "", {200, 60, 40}));
        ILOT_RETURN_IF_ERROR(ReadList(rd, root, "movables", &sc.movables,
                                      [&](const YAML::Node& n, const std::string& f, std::size_t) {
                                        return yaml::ReadMovable(rd, n, f);
                                      }));
        ILOT_RETURN_IF_ERROR(ReadList(
            rd, root, "zones", &sc.zones,
            [&](const YAML::Node& n, const std::string& f, std::size_t) -> absl::StatusOr<Zone> {
              ILOT_ASSIGN_OR_RETURN(Zone z, yaml::ReadZone(rd, n, f));
              if (sc.FindZone(z.name) >= 0)
                return rd.Error(n["name"], f + ".name", "duplicate zone name");
              return z;
            }));
        ILOT_RETURN_IF_ERROR(ReadList(rd, root, "stations", &sc.stations,
                                      [&](const YAML::Node& n, const std::string& f, std::size_t) {
                                        return yaml::ReadStation(rd, n, f, sc);
                                      }));
        ILOT_ASSIGN_OR_RETURN(sc.cycle, yaml::ReadCycle(rd, root, sc));
        // Each sensor gets its own noise seed derived from the scenario seed and its index.
        ILOT_RETURN_IF_ERROR(
            ReadList(rd, root, "sensors", &sc.sensors,
                     [&](const YAML::Node& n, const std::string& f, std::size_t i) {
                       return ReadSensor(rd, n, f, sc.sensors, sc.seed * 7919u + 17u * (i + 1));
                     }));
        ILOT_RETURN_IF_ERROR(
            ReadList(rd, root, "people", &sc.people,
                     [&](const YAML::Node& n, const std::string& f, std::size_t i) {
                       return yaml::ReadPerson(rd, n, f, sc, sc.seed + 101u * (i + 1));
                     }));
        ILOT_ASSIGN_OR_RETURN(sc.safety, risk::ReadMonitorSection(rd, root["safety"], "safety"));
        return sc;
      });
}

absl::Status CheckPlanningRobot(const Scenario& scenario, const robot::RobotModel& planning_robot) {
  const std::vector<robot::Joint>& a = scenario.robot.joints();
  const std::vector<robot::Joint>& b = planning_robot.joints();
  bool same = a.size() == b.size();
  for (std::size_t i = 0; same && i < a.size(); ++i) same = a[i].name == b[i].name;
  if (same) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat("--robot ", planning_robot.name(),
                                                 ": its joints are not those of the scenario's ",
                                                 scenario.robot.name()));
}

}  // namespace ilot::scenario
