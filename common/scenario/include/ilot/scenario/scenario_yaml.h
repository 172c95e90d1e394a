// The sections of a scenario file (scenarios/README.md), one reader each, so that each can be
// tested on its own; Scenario::Parse reads the top level and assembles them in file order.
// Errors name file:line:column and the field; unknown keys are rejected.
//   util::ReadYaml<Zone>(text, "z.yaml", [](const util::YamlReader& rd, const YAML::Node& root) {
//     return scenario::yaml::ReadZone(rd, root, "zone");
//   });
#pragma once
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/robot/robot_model.h"
#include "ilot/scenario/scenario.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::scenario::yaml {

/// root["robot"]: loads the model (robot_text, if given, instead of the file), the base pose and
/// the initial joint values into sc (robot_path, robot_text, robot, X_W_R, q_initial).
absl::Status ReadRobot(const util::YamlReader& rd, const YAML::Node& root,
                       std::optional<std::string> robot_text, Scenario* sc);
/// root["grid"] in the robot base frame 0 (`frame: base`, or `frame: cell` = origin in W for an
/// unrotated base); without it the robot's reference_grid, else the thesis grid from the floor.
absl::StatusOr<grid::WorkspaceGrid> ReadGrid(const util::YamlReader& rd, const YAML::Node& root,
                                             const robot::RobotModel& robot,
                                             const Eigen::Isometry3d& X_W0);
absl::StatusOr<Movable> ReadMovable(const util::YamlReader& rd, const YAML::Node& n,
                                    const std::string& field);
absl::StatusOr<Zone> ReadZone(const util::YamlReader& rd, const YAML::Node& n,
                              const std::string& field);
/// A station's joints over sc.q_initial; names must be unique in sc.stations.
absl::StatusOr<Station> ReadStation(const util::YamlReader& rd, const YAML::Node& n,
                                    const std::string& field, const Scenario& sc);
/// root["robot"]["cycle"] over sc.stations, nullopt when absent.
absl::StatusOr<std::optional<RobotCycle>> ReadCycle(const util::YamlReader& rd,
                                                    const YAML::Node& root, const Scenario& sc);
/// A person and its script; zones named by wander steps must be in sc.zones.
absl::StatusOr<Person> ReadPerson(const util::YamlReader& rd, const YAML::Node& n,
                                  const std::string& field, const Scenario& sc, std::uint64_t seed);

}  // namespace ilot::scenario::yaml
