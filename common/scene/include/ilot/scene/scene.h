// Static scenes for offline planning and benchmarks: boxes, cylinders, capsules and spheres in the
// robot base frame (frame 0), each an obstacle or a human (format: scenes/README.md), their
// voxelisation into a workspace grid, and seeded random table clutter (the thesis's Figure 60
// environments).
//
//   auto scene = ilot::scene::Scene::Load("scenes/scara-clutter.yaml");
//   std::vector<uint8_t> labels = ilot::scene::Voxelize(*scene, robot.reference_grid().value());
//   auto occupied = ilot::scene::OccupiedCells(labels);   // for cspace::CSpaceProjection::Rebuild
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/cspace/cspace_projection.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/robot/shapes.h"

namespace ilot::scene {

struct SceneObject {
  std::string name;
  robot::Shape shape;  ///< base frame, metres
  bool human = false;
};

struct Scene {
  std::string name;
  std::vector<SceneObject> objects;

  /// Reads a scene file. Errors name the file, line:column and field.
  static absl::StatusOr<Scene> Load(const std::string& path);
  /// `source` names the text in error messages.
  static absl::StatusOr<Scene> Parse(const std::string& yaml_text, const std::string& source);
  /// The scene as YAML in the same format (round-trips through Parse).
  [[nodiscard]] std::string ToYaml() const;
};

/// One byte per grid cell, a cspace::Label value: a cell is occupied by an object when the object
/// comes within half a cell edge of the cell centre (so objects thinner than a cell still leave
/// no holes); human wins where both touch.
std::vector<uint8_t> Voxelize(const Scene& scene, const grid::WorkspaceGrid& grid);

/// The occupied cells of a label grid, for CSpaceProjection::Rebuild.
std::vector<cspace::LabelledCell> OccupiedCells(std::span<const uint8_t> labels);

/// Seeded random clutter on a table (boxes and upright cylinders standing on z = table_z).
struct ClutterOptions {
  int objects = 8;
  double table_z = -0.40;                   ///< base frame, m
  double r_min = 0.20, r_max = 0.60;        ///< distance of object centres from the base axis, m
  double half_min = 0.03, half_max = 0.07;  ///< footprint half size, m
  double top_min = -0.25, top_max = -0.12;  ///< object top height (low objects), m
  double tall_share = 0.15;                 ///< share of tall posts, top at tall_top
  double tall_top = 0.0;
  /// Points (base frame, x-y) that must stay clear: no object footprint within keep_clear_m.
  std::vector<Eigen::Vector2d> keep_clear{};
  double keep_clear_m = 0.10;
};
Scene RandomClutter(uint32_t seed, const ClutterOptions& options);

}  // namespace ilot::scene
