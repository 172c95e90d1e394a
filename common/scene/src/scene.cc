#include "ilot/scene/scene.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/robot/robot_yaml.h"
#include "ilot/util/status_macros.h"
#include "ilot/util/text_file.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::scene {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d RpyDeg(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z() * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y() * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x() * kDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

absl::StatusOr<SceneObject> ReadObject(const util::YamlReader& rd, const YAML::Node& n,
                                       const std::string& field) {
  if (!n.IsMap()) return rd.Error(n, field, "expected a map with a 'type'");
  SceneObject o;
  ILOT_ASSIGN_OR_RETURN(o.name, rd.String(n, "name", field, field));
  ILOT_ASSIGN_OR_RETURN(o.human, rd.Bool(n, "human", field, false));
  ILOT_ASSIGN_OR_RETURN(o.shape, robot::yaml::ReadShape(rd, n, field, {"name", "human"}));
  return o;
}

// A YAML double-quoted scalar: any name (brackets, commas, quotes, control bytes) parses back
// to the same string inside the flow maps ToYaml writes.
std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      absl::StrAppendFormat(&out, "\\x%02x", c);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::string V3(const Eigen::Vector3d& v) {
  return absl::StrFormat("[%.6g, %.6g, %.6g]", v.x(), v.y(), v.z());
}

}  // namespace

absl::StatusOr<Scene> Scene::Load(const std::string& path) {
  std::string text;
  ILOT_ASSIGN_OR_RETURN(text, util::ReadTextFile(path));
  return Parse(text, path);
}

absl::StatusOr<Scene> Scene::Parse(const std::string& yaml_text, const std::string& source) {
  return util::ReadYaml<Scene>(
      yaml_text, source,
      [&](const util::YamlReader& rd, const YAML::Node& root) -> absl::StatusOr<Scene> {
        ILOT_RETURN_IF_ERROR(rd.Keys(root, "scene", {"name", "frame", "objects"}));
        Scene s;
        std::string frame;
        ILOT_ASSIGN_OR_RETURN(s.name, rd.String(root, "name", "scene", source));
        ILOT_ASSIGN_OR_RETURN(frame, rd.String(root, "frame", "scene", "base"));
        if (frame != "base") {
          return rd.Error(root["frame"], "frame",
                          "only 'base' (the robot base frame) is supported");
        }
        const YAML::Node list = root["objects"];
        if (!list.IsDefined())
          return rd.Error(root, "objects", "missing (use 'objects: []' for an empty scene)");
        if (!list.IsSequence()) return rd.Error(list, "objects", "expected a list");
        for (size_t i = 0; i < list.size(); ++i) {
          SceneObject o;
          ILOT_ASSIGN_OR_RETURN(o, ReadObject(rd, list[i], absl::StrCat("objects[", i, "]")));
          s.objects.push_back(std::move(o));
        }
        return s;
      });
}

std::string Scene::ToYaml() const {
  std::string out = absl::StrCat("name: ", Quoted(name),
                                 "\nframe: base\nobjects:", objects.empty() ? " []\n" : "\n");
  for (const SceneObject& o : objects) {
    const robot::Shape& sh = o.shape;
    absl::StrAppend(&out, "  - {name: ", Quoted(o.name),
                    ", type: ", std::string(robot::ShapeTypeName(sh.type)));
    switch (sh.type) {
      case robot::ShapeType::kSphere:
        absl::StrAppend(&out, ", center: ", V3(sh.a),
                        ", radius: ", absl::StrFormat("%.6g", sh.radius));
        break;
      case robot::ShapeType::kCapsule:
      case robot::ShapeType::kCylinder:
        absl::StrAppend(&out, ", a: ", V3(sh.a), ", b: ", V3(sh.b),
                        ", radius: ", absl::StrFormat("%.6g", sh.radius));
        break;
      case robot::ShapeType::kBox: {
        const Eigen::Vector3d ypr = sh.rotation.eulerAngles(2, 1, 0) / kDeg;
        absl::StrAppend(&out, ", center: ", V3(sh.a), ", half: ", V3(sh.half),
                        ", rpy_deg: ", V3({ypr[2], ypr[1], ypr[0]}));
        break;
      }
    }
    absl::StrAppend(&out, o.human ? ", human: true}\n" : "}\n");
  }
  return out;
}

std::vector<uint8_t> Voxelize(const Scene& scene, const grid::WorkspaceGrid& grid) {
  std::vector<uint8_t> labels(static_cast<size_t>(grid.Cells()), 0);
  const double margin = grid.cell_m / 2;
  for (const SceneObject& o : scene.objects) {
    const Eigen::Vector3d c = o.shape.BoundingCenter();
    const double r = o.shape.BoundingRadius() + margin;
    std::array<int, 3> lo{}, hi{};
    for (int a = 0; a < 3; ++a) {
      lo[a] =
          std::max(0, static_cast<int>(std::floor((c[a] - r - grid.origin_0[a]) / grid.cell_m)));
      hi[a] = std::min(grid.dims[a] - 1,
                       static_cast<int>(std::floor((c[a] + r - grid.origin_0[a]) / grid.cell_m)));
    }
    const uint8_t label =
        static_cast<uint8_t>(o.human ? cspace::Label::kHuman : cspace::Label::kObstacle);
    for (int k = lo[2]; k <= hi[2]; ++k) {
      for (int j = lo[1]; j <= hi[1]; ++j) {
        for (int i = lo[0]; i <= hi[0]; ++i) {
          const int64_t f = grid.Flat(i, j, k);
          uint8_t& l = labels[static_cast<size_t>(f)];
          if (l == static_cast<uint8_t>(cspace::Label::kHuman)) continue;
          if (robot::DistanceToPoint(o.shape, grid.Center(f)) <= margin) l = label;
        }
      }
    }
  }
  return labels;
}

std::vector<cspace::LabelledCell> OccupiedCells(std::span<const uint8_t> labels) {
  std::vector<cspace::LabelledCell> out;
  for (size_t c = 0; c < labels.size(); ++c) {
    if (labels[c] != 0)
      out.push_back({static_cast<int64_t>(c), static_cast<cspace::Label>(labels[c])});
  }
  return out;
}

Scene RandomClutter(uint32_t seed, const ClutterOptions& opt) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u01(rng); };
  Scene s;
  s.name = absl::StrCat("clutter-", seed);
  int attempts = 0;
  while (static_cast<int>(s.objects.size()) < opt.objects && attempts++ < 1000) {
    const double rho = std::sqrt(uni(opt.r_min * opt.r_min, opt.r_max * opt.r_max));
    const double phi = uni(-std::numbers::pi, std::numbers::pi);
    const Eigen::Vector2d xy(rho * std::cos(phi), rho * std::sin(phi));
    const double hx = uni(opt.half_min, opt.half_max), hy = uni(opt.half_min, opt.half_max);
    const double footprint = std::hypot(hx, hy);
    bool clear = true;
    for (const Eigen::Vector2d& p : opt.keep_clear) {
      if ((p - xy).norm() < footprint + opt.keep_clear_m) clear = false;
    }
    if (!clear) continue;
    const double top = u01(rng) < opt.tall_share ? opt.tall_top : uni(opt.top_min, opt.top_max);
    const int idx = static_cast<int>(s.objects.size());
    SceneObject o;
    if (u01(rng) < 0.5) {
      const double yaw = uni(0, 90);
      o.name = absl::StrCat("box", idx);
      o.shape = robot::Shape::Box({xy.x(), xy.y(), 0.5 * (opt.table_z + top)},
                                  {hx, hy, 0.5 * (top - opt.table_z)}, RpyDeg({0, 0, yaw}));
    } else {
      o.name = absl::StrCat("cylinder", idx);
      o.shape = robot::Shape::Cylinder({xy.x(), xy.y(), opt.table_z}, {xy.x(), xy.y(), top},
                                       0.5 * (hx + hy));
    }
    s.objects.push_back(std::move(o));
  }
  return s;
}

}  // namespace ilot::scene
