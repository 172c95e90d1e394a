// The sections of a robot file (robots/README.md), one reader each, so that each can be tested
// on its own; RobotModel::Parse and Part::Parse assemble them. Errors name file:line:column and
// the field; unknown keys are rejected (a typo such as `min_dg` is an error, not a default).
//   util::ReadYaml<std::vector<Joint>>(text, "r.yaml", [](const auto& rd, const YAML::Node& root) {
//     return robot::yaml::ReadJoints(rd, root);
//   });
#pragma once
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/robot/robot_model.h"
#include "ilot/robot/shapes.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::robot::yaml {

// Physical limits of what the loaders accept (robots/README.md "Limits"): beyond them a value
// is a typo or an attack, and would make FCL, OctoMap or the LUT builder fail or never finish.
inline constexpr double kMaxCoordinateM = 100;  ///< |x|, |y|, |z| of any point or pose
inline constexpr double kMinSizeM = 1e-4;       ///< radii, half extents
inline constexpr double kMaxSizeM = 100;
inline constexpr double kMaxRevoluteDeg = 720;  ///< |limit| of a revolute joint
inline constexpr double kMaxPrismaticM = 10;    ///< |limit| of a prismatic joint
inline constexpr double kMinStepDeg = 0.01;     ///< C-space step of a revolute joint
inline constexpr double kMaxStepDeg = 360;
inline constexpr double kMinStepM = 1e-4;  ///< C-space step of a prismatic joint
inline constexpr double kMaxStepM = 10;

/// parent[key] = {xyz, rpy_deg} (identity when the key is absent).
absl::StatusOr<Eigen::Isometry3d> ReadPose(const util::YamlReader& rd, const YAML::Node& parent,
                                           const std::string& key, const std::string& field);
/// One shape {type: sphere|capsule|cylinder|box, ...}; `extra_keys` are keys the caller reads
/// from the same map (a scene object's name).
absl::StatusOr<Shape> ReadShape(const util::YamlReader& rd, const YAML::Node& n,
                                const std::string& field,
                                const std::set<std::string>& extra_keys = {});
/// parent["shapes"]: a non-empty list of shapes.
absl::StatusOr<std::vector<Shape>> ReadShapes(const util::YamlReader& rd, const YAML::Node& parent,
                                              const std::string& field);
/// root["joints"]: the DH chain (limits in rad / m), names unique.
absl::StatusOr<std::vector<Joint>> ReadJoints(const util::YamlReader& rd, const YAML::Node& root);
/// root["cspace"]: the planning axes, the first joints of the chain in order.
absl::StatusOr<std::vector<CSpaceAxis>> ReadCSpace(const util::YamlReader& rd,
                                                   const YAML::Node& root,
                                                   const std::vector<Joint>& joints);

/// root["wrist"]: how the non-planning joints are handled.
struct WristSpec {
  WristMode mode = WristMode::kEnvelope;
  std::vector<double> rest;  ///< value of every joint when not planned
  int center_frame = 0;      ///< planning frame of the wrist centre
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
};
absl::StatusOr<WristSpec> ReadWrist(const util::YamlReader& rd, const YAML::Node& root,
                                    const std::vector<Joint>& joints, int n_plan);
/// A workspace grid map {origin, cell, dims} (keys not checked: callers allow their own).
absl::StatusOr<grid::WorkspaceGrid> ReadWorkspaceGrid(const util::YamlReader& rd,
                                                      const YAML::Node& g,
                                                      const std::string& field);
/// root["reference_grid"] = {origin, cell, dims}, nullopt when absent.
absl::StatusOr<std::optional<grid::WorkspaceGrid>> ReadReferenceGrid(const util::YamlReader& rd,
                                                                     const YAML::Node& root);
/// root["bodies"]: a non-empty list of bodies on frames 0..n_joints.
/// The optional `safety:` block (control points, stopping data); empty without it.
absl::StatusOr<SafetyData> ReadSafety(const util::YamlReader& rd, const YAML::Node& root,
                                      int n_joints);
absl::StatusOr<std::vector<Body>> ReadBodies(const util::YamlReader& rd, const YAML::Node& root,
                                             int n_joints, int n_plan);

}  // namespace ilot::robot::yaml
