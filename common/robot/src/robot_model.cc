#include "ilot/robot/robot_model.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "ilot/robot/robot_yaml.h"
#include "ilot/util/text_file.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::robot {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int64_t kMaxCSpaceCells = int64_t{1} << 27;
constexpr int kMaxAxisCells = 256;

using util::YamlReader;

Eigen::Matrix3d RpyDeg(const Eigen::Vector3d& rpy_deg) {
  return (Eigen::AngleAxisd(rpy_deg.z() * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy_deg.y() * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy_deg.x() * kDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

absl::StatusOr<Joint> ReadJoint(const YamlReader& rd, const YAML::Node& n, const std::string& f) {
  ILOT_RETURN_IF_ERROR(rd.Keys(
      n, f,
      {"name", "type", "d", "r", "theta_deg", "alpha_deg", "min_deg", "max_deg", "min", "max"}));
  Joint j;
  ILOT_ASSIGN_OR_RETURN(j.name, rd.String(n, "name", f, std::nullopt));
  std::string type;
  ILOT_ASSIGN_OR_RETURN(type, rd.String(n, "type", f, "revolute"));
  if (type == "revolute") {
    j.type = JointType::kRevolute;
  } else if (type == "prismatic") {
    j.type = JointType::kPrismatic;
  } else {
    return rd.Error(n["type"], f + ".type",
                    absl::StrCat("unknown joint type '", type, "' (revolute, prismatic)"));
  }
  ILOT_ASSIGN_OR_RETURN(
      j.d, rd.InRange(n, "d", f, 0.0, -yaml::kMaxCoordinateM, yaml::kMaxCoordinateM, "m"));
  ILOT_ASSIGN_OR_RETURN(
      j.r, rd.InRange(n, "r", f, 0.0, -yaml::kMaxCoordinateM, yaml::kMaxCoordinateM, "m"));
  double theta_deg = 0, alpha_deg = 0;
  ILOT_ASSIGN_OR_RETURN(theta_deg, rd.Number(n, "theta_deg", f, 0.0));
  ILOT_ASSIGN_OR_RETURN(alpha_deg, rd.Number(n, "alpha_deg", f, 0.0));
  j.theta = theta_deg * kDeg;
  j.alpha = alpha_deg * kDeg;
  const bool revolute = j.type == JointType::kRevolute;
  const double limit = revolute ? yaml::kMaxRevoluteDeg : yaml::kMaxPrismaticM;
  const char* unit = revolute ? "deg" : "m";
  ILOT_ASSIGN_OR_RETURN(
      j.min, rd.InRange(n, revolute ? "min_deg" : "min", f, std::nullopt, -limit, limit, unit));
  ILOT_ASSIGN_OR_RETURN(
      j.max, rd.InRange(n, revolute ? "max_deg" : "max", f, std::nullopt, -limit, limit, unit));
  if (revolute) {
    j.min *= kDeg;
    j.max *= kDeg;
  }
  if (j.min > j.max) {
    return rd.Error(n, f, absl::StrFormat("limits min > max (%g > %g)", j.min, j.max));
  }
  return j;
}

/// One planning axis for joint j with its step (degrees or metres) from the file.
absl::StatusOr<CSpaceAxis> MakeAxis(const YamlReader& rd, const YAML::Node& step_node,
                                    const std::string& f, int index, const Joint& j, double step,
                                    bool periodic, const YAML::Node& periodic_node) {
  if (!(step > 0)) {
    return rd.Error(step_node, f, absl::StrCat("resolution must be > 0, got ", step));
  }
  const bool revolute = j.type == JointType::kRevolute;
  const double lo = revolute ? yaml::kMinStepDeg : yaml::kMinStepM;
  const double hi = revolute ? yaml::kMaxStepDeg : yaml::kMaxStepM;
  if (step < lo || step > hi) {
    return rd.Error(step_node, f,
                    absl::StrFormat("step %g %s is outside [%g, %g] %s", step,
                                    revolute ? "deg" : "m", lo, hi, revolute ? "deg" : "m"));
  }
  CSpaceAxis ax;
  ax.joint = index;
  ax.step = j.type == JointType::kRevolute ? step * kDeg : step;
  ax.limit_min = j.min;
  ax.limit_max = j.max;
  ax.periodic = periodic;
  if (ax.periodic) {
    if (j.type != JointType::kRevolute) {
      return rd.Error(periodic_node, "cspace.periodic", j.name + " is prismatic: cannot wrap");
    }
    const double turns = 2 * std::numbers::pi / ax.step;
    ax.cells = static_cast<int>(std::lround(turns));
    if (std::abs(turns - ax.cells) > 1e-6) {
      return rd.Error(step_node, f, "a periodic axis needs a step that divides 360 degrees");
    }
    ax.min = -std::numbers::pi;
  } else {
    ax.min = j.min;
    // In double first: a tiny step must not overflow the cast (and pass as one cell).
    const double cells = std::ceil((j.max - j.min) / ax.step - 1e-9);
    if (!(cells <= kMaxAxisCells)) {
      return rd.Error(
          step_node, f,
          absl::StrFormat("%.3g cells on %s: at most %d per axis", cells, j.name, kMaxAxisCells));
    }
    ax.cells = std::max(1, static_cast<int>(cells));
  }
  if (ax.cells > kMaxAxisCells) {
    return rd.Error(
        step_node, f,
        absl::StrFormat("%d cells on %s: at most %d per axis", ax.cells, j.name, kMaxAxisCells));
  }
  return ax;
}

absl::StatusOr<Body> ReadBody(const YamlReader& rd, const YAML::Node& n, const std::string& f,
                              int n_joints, int n_plan) {
  ILOT_RETURN_IF_ERROR(rd.Keys(n, f, {"name", "frame", "envelope", "shapes"}));
  Body b;
  ILOT_ASSIGN_OR_RETURN(b.name, rd.String(n, "name", f, std::nullopt));
  double frame = 0;
  ILOT_ASSIGN_OR_RETURN(frame, rd.Number(n, "frame", f, std::nullopt));
  b.frame = static_cast<int>(frame);
  if (b.frame < 0 || b.frame > n_joints || b.frame != frame) {
    return rd.Error(n["frame"], f + ".frame",
                    absl::StrFormat("frame must be an integer in 0..%d", n_joints));
  }
  ILOT_ASSIGN_OR_RETURN(b.envelope, rd.Bool(n, "envelope", f, false));
  if (b.envelope && b.frame > n_plan) {
    return rd.Error(n["frame"], f + ".frame", "an envelope body must sit on a planning frame");
  }
  ILOT_ASSIGN_OR_RETURN(b.shapes, yaml::ReadShapes(rd, n, f));
  return b;
}

void AppendShape(std::string& out, const Shape& s) {
  absl::StrAppendFormat(&out, "%s a=%.17g,%.17g,%.17g b=%.17g,%.17g,%.17g r=%.17g",
                        ShapeTypeName(s.type), s.a.x(), s.a.y(), s.a.z(), s.b.x(), s.b.y(), s.b.z(),
                        s.radius);
  if (s.type == ShapeType::kBox) {
    absl::StrAppendFormat(&out, " half=%.17g,%.17g,%.17g R=", s.half.x(), s.half.y(), s.half.z());
    for (int i = 0; i < 9; ++i) absl::StrAppendFormat(&out, "%.17g,", s.rotation(i / 3, i % 3));
  }
  out += "\n";
}

}  // namespace

namespace yaml {

absl::StatusOr<Eigen::Isometry3d> ReadPose(const YamlReader& rd, const YAML::Node& parent,
                                           const std::string& key, const std::string& field) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const YAML::Node n = YamlReader::Child(parent, key);
  if (!n.IsDefined()) return X;
  if (!n.IsMap()) return rd.Error(n, field + "." + key, "expected a map {xyz, rpy_deg}");
  ILOT_RETURN_IF_ERROR(rd.Keys(n, field + "." + key, {"xyz", "rpy_deg"}));
  Eigen::Vector3d xyz, rpy;
  ILOT_ASSIGN_OR_RETURN(xyz, rd.Vec3(n, "xyz", field + "." + key, Eigen::Vector3d::Zero()));
  ILOT_ASSIGN_OR_RETURN(rpy, rd.Vec3(n, "rpy_deg", field + "." + key, Eigen::Vector3d::Zero()));
  X.translation() = xyz;
  X.linear() = RpyDeg(rpy);
  return X;
}

absl::StatusOr<Shape> ReadShape(const YamlReader& rd, const YAML::Node& n, const std::string& field,
                                const std::set<std::string>& extra_keys) {
  if (!n.IsMap()) return rd.Error(n, field, "expected a map with a 'type'");
  std::set<std::string> keys = {"type", "center", "radius", "a", "b", "half", "rpy_deg"};
  keys.insert(extra_keys.begin(), extra_keys.end());
  ILOT_RETURN_IF_ERROR(rd.Keys(n, field, keys));
  std::string type;
  ILOT_ASSIGN_OR_RETURN(type, rd.String(n, "type", field, std::nullopt));
  auto radius = [&]() -> absl::StatusOr<double> {
    double r = 0;
    ILOT_ASSIGN_OR_RETURN(r, rd.Number(n, "radius", field, std::nullopt));
    if (r < 0) return rd.Error(n["radius"], field + ".radius", absl::StrCat("negative radius ", r));
    if (r == 0) return rd.Error(n["radius"], field + ".radius", "radius must be > 0");
    return rd.InRange(n, "radius", field, std::nullopt, kMinSizeM, kMaxSizeM, "m");
  };
  auto point = [&](const char* key) {
    return rd.Vec3InRange(n, key, field, std::nullopt, -kMaxCoordinateM, kMaxCoordinateM, "m");
  };
  if (type == "sphere") {
    Eigen::Vector3d c;
    double r = 0;
    ILOT_ASSIGN_OR_RETURN(c, point("center"));
    ILOT_ASSIGN_OR_RETURN(r, radius());
    return Shape::Sphere(c, r);
  }
  if (type == "capsule" || type == "cylinder") {
    Eigen::Vector3d a, b;
    double r = 0;
    ILOT_ASSIGN_OR_RETURN(a, point("a"));
    ILOT_ASSIGN_OR_RETURN(b, point("b"));
    ILOT_ASSIGN_OR_RETURN(r, radius());
    if (type == "cylinder" && (a - b).norm() <= 0) {
      return rd.Error(n, field, "cylinder axis ends a and b coincide");
    }
    return type == "capsule" ? Shape::Capsule(a, b, r) : Shape::Cylinder(a, b, r);
  }
  if (type == "box") {
    Eigen::Vector3d c, half, rpy;
    ILOT_ASSIGN_OR_RETURN(c, point("center"));
    ILOT_ASSIGN_OR_RETURN(half, rd.Vec3(n, "half", field, std::nullopt));
    for (int i = 0; i < 3; ++i) {
      if (half[i] <= 0) {
        return rd.Error(n["half"], field + ".half",
                        absl::StrCat("half extents must be > 0, got ", half[i]));
      }
    }
    ILOT_ASSIGN_OR_RETURN(
        half, rd.Vec3InRange(n, "half", field, std::nullopt, kMinSizeM, kMaxSizeM, "m"));
    ILOT_ASSIGN_OR_RETURN(
        rpy, rd.Vec3InRange(n, "rpy_deg", field, Eigen::Vector3d::Zero(), -720, 720, "deg"));
    return Shape::Box(c, half, RpyDeg(rpy));
  }
  return rd.Error(n["type"], field + ".type",
                  absl::StrCat("unknown shape '", type, "' (sphere, capsule, cylinder, box)"));
}

absl::StatusOr<std::vector<Shape>> ReadShapes(const YamlReader& rd, const YAML::Node& parent,
                                              const std::string& field) {
  const YAML::Node list = YamlReader::Child(parent, "shapes");
  if (!list.IsDefined() || !list.IsSequence() || list.size() == 0) {
    return rd.Error(list.IsDefined() ? list : parent, field + ".shapes",
                    "expected a non-empty list of shapes");
  }
  std::vector<Shape> shapes;
  for (size_t i = 0; i < list.size(); ++i) {
    Shape s;
    ILOT_ASSIGN_OR_RETURN(s, ReadShape(rd, list[i], absl::StrCat(field, ".shapes[", i, "]")));
    shapes.push_back(s);
  }
  return shapes;
}

absl::StatusOr<std::vector<Joint>> ReadJoints(const YamlReader& rd, const YAML::Node& root) {
  const YAML::Node jl = root["joints"];
  if (!jl.IsDefined() || !jl.IsSequence() || jl.size() == 0) {
    return rd.Error(jl.IsDefined() ? jl : root, "joints", "expected a non-empty list of joints");
  }
  std::vector<Joint> joints;
  for (size_t i = 0; i < jl.size(); ++i) {
    const std::string f = absl::StrCat("joints[", i, "]");
    Joint j;
    ILOT_ASSIGN_OR_RETURN(j, ReadJoint(rd, jl[i], f));
    for (const Joint& k : joints) {
      if (k.name == j.name) {
        return rd.Error(jl[i]["name"], f + ".name",
                        absl::StrCat("duplicate joint name '", j.name, "'"));
      }
    }
    joints.push_back(j);
  }
  return joints;
}

absl::StatusOr<std::vector<CSpaceAxis>> ReadCSpace(const YamlReader& rd, const YAML::Node& root,
                                                   const std::vector<Joint>& joints) {
  const YAML::Node cs = root["cspace"];
  if (!cs.IsDefined() || !cs.IsMap()) return rd.Error(root, "cspace", "required map is missing");
  ILOT_RETURN_IF_ERROR(rd.Keys(cs, "cspace", {"joints", "step", "periodic"}));
  std::vector<std::string> names, periodic;
  ILOT_ASSIGN_OR_RETURN(names, rd.Names(cs, "joints", "cspace"));
  if (names.empty()) {
    return rd.Error(cs["joints"].IsDefined() ? cs["joints"] : cs, "cspace.joints",
                    "expected a non-empty list");
  }
  const YAML::Node steps = cs["step"];
  if (!steps.IsDefined() || !steps.IsSequence() || steps.size() != names.size()) {
    return rd.Error(steps.IsDefined() ? steps : cs, "cspace.step",
                    absl::StrCat("expected one step per C-space joint (", names.size(),
                                 "): degrees for revolute, metres for prismatic"));
  }
  ILOT_ASSIGN_OR_RETURN(periodic, rd.Names(cs, "periodic", "cspace"));
  std::vector<CSpaceAxis> axes;
  int64_t total = 1;
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string& jn = names[i];
    const std::string f = absl::StrCat("cspace.joints[", i, "]");
    const auto it =
        std::find_if(joints.begin(), joints.end(), [&](const Joint& j) { return j.name == jn; });
    if (it == joints.end()) {
      return rd.Error(cs["joints"][i], f, absl::StrCat("unknown joint '", jn, "'"));
    }
    if (it - joints.begin() != static_cast<std::ptrdiff_t>(i)) {
      return rd.Error(cs["joints"][i], f,
                      "C-space joints must be the first joints of the chain, in chain order");
    }
    const std::string fs = absl::StrCat("cspace.step[", i, "]");
    double step = 0;
    ILOT_ASSIGN_OR_RETURN(step, rd.NumberAt(steps[i], fs));
    const bool wraps = std::find(periodic.begin(), periodic.end(), jn) != periodic.end();
    CSpaceAxis ax;
    ILOT_ASSIGN_OR_RETURN(
        ax, MakeAxis(rd, steps[i], fs, static_cast<int>(i), *it, step, wraps, cs["periodic"]));
    total *= ax.cells;
    if (total > kMaxCSpaceCells) {
      return rd.Error(
          cs, "cspace",
          absl::StrFormat("C-space too large for memory: more than %d cells", kMaxCSpaceCells));
    }
    axes.push_back(ax);
  }
  return axes;
}

absl::StatusOr<WristSpec> ReadWrist(const YamlReader& rd, const YAML::Node& root,
                                    const std::vector<Joint>& joints, int n_plan) {
  WristSpec w;
  for (const Joint& j : joints) w.rest.push_back(std::clamp(0.0, j.min, j.max));
  w.center_frame = n_plan;
  const YAML::Node wr = root["wrist"];
  if (!wr.IsDefined()) return w;
  ILOT_RETURN_IF_ERROR(rd.Keys(wr, "wrist", {"mode", "fixed", "center"}));
  std::string mode;
  ILOT_ASSIGN_OR_RETURN(mode, rd.String(wr, "mode", "wrist", "envelope"));
  if (mode == "envelope") {
    w.mode = WristMode::kEnvelope;
  } else if (mode == "fixed") {
    w.mode = WristMode::kFixed;
  } else {
    return rd.Error(wr["mode"], "wrist.mode", "expected 'envelope' or 'fixed'");
  }
  if (const YAML::Node fx = wr["fixed"]; fx.IsDefined()) {
    if (!fx.IsMap()) return rd.Error(fx, "wrist.fixed", "expected a map joint -> value");
    for (const auto& kv : fx) {
      std::string jn;
      ILOT_ASSIGN_OR_RETURN(jn, rd.Name(kv.first, "wrist.fixed"));
      const auto it =
          std::find_if(joints.begin(), joints.end(), [&](const Joint& j) { return j.name == jn; });
      if (it == joints.end() || it - joints.begin() < n_plan) {
        return rd.Error(kv.first, "wrist.fixed",
                        absl::StrCat("'", jn, "' is not a non-planning joint"));
      }
      double v = 0;
      ILOT_ASSIGN_OR_RETURN(v, rd.NumberAt(kv.second, "wrist.fixed." + jn));
      if (it->type == JointType::kRevolute) v *= kDeg;
      if (v < it->min || v > it->max) {
        return rd.Error(kv.second, "wrist.fixed." + jn, "value outside the joint limits");
      }
      w.rest[static_cast<size_t>(it - joints.begin())] = v;
    }
  }
  if (const YAML::Node c = wr["center"]; c.IsDefined()) {
    ILOT_RETURN_IF_ERROR(rd.Keys(c, "wrist.center", {"frame", "xyz"}));
    ILOT_ASSIGN_OR_RETURN(w.center_frame, rd.Int(c, "frame", "wrist.center", std::nullopt));
    if (w.center_frame < 0 || w.center_frame > n_plan) {
      return rd.Error(c, "wrist.center.frame", "must be a planning frame 0..N");
    }
    ILOT_ASSIGN_OR_RETURN(w.center, rd.Vec3(c, "xyz", "wrist.center", std::nullopt));
  }
  return w;
}

absl::StatusOr<std::optional<grid::WorkspaceGrid>> ReadReferenceGrid(const YamlReader& rd,
                                                                     const YAML::Node& root) {
  const YAML::Node g = root["reference_grid"];
  if (!g.IsDefined()) return std::nullopt;
  ILOT_RETURN_IF_ERROR(rd.Keys(g, "reference_grid", {"origin", "cell", "dims"}));
  grid::WorkspaceGrid wg;
  ILOT_ASSIGN_OR_RETURN(wg, ReadWorkspaceGrid(rd, g, "reference_grid"));
  return wg;
}

absl::StatusOr<grid::WorkspaceGrid> ReadWorkspaceGrid(const YamlReader& rd, const YAML::Node& g,
                                                      const std::string& field) {
  grid::WorkspaceGrid wg;
  ILOT_ASSIGN_OR_RETURN(wg.origin_0, rd.Vec3InRange(g, "origin", field, std::nullopt,
                                                    -grid::kMaxOriginM, grid::kMaxOriginM, "m"));
  ILOT_ASSIGN_OR_RETURN(wg.cell_m, rd.Positive(g, "cell", field, std::nullopt));
  ILOT_ASSIGN_OR_RETURN(
      wg.cell_m, rd.InRange(g, "cell", field, std::nullopt, grid::kMinCellM, grid::kMaxCellM, "m"));
  const YAML::Node d = YamlReader::Child(g, "dims");
  if (!d.IsSequence() || d.size() != 3) {
    return rd.Error(d.IsDefined() ? d : g, field + ".dims", "expected 3 integers");
  }
  for (size_t i = 0; i < 3; ++i) {
    const std::string fi = absl::StrCat(field, ".dims[", i, "]");
    ILOT_ASSIGN_OR_RETURN(wg.dims[i], rd.IntAt(d[i], fi));
    if (wg.dims[i] < 1 || wg.dims[i] > grid::kMaxCellsPerAxis) {
      return rd.Error(d[i], fi, absl::StrCat("must be in 1..", grid::kMaxCellsPerAxis));
    }
  }
  if (wg.Cells() > grid::kMaxCells) {
    return rd.Error(d, field + ".dims", absl::StrCat("more than ", grid::kMaxCells, " cells"));
  }
  return wg;
}

absl::StatusOr<SafetyData> ReadSafety(const YamlReader& rd, const YAML::Node& root, int n_joints) {
  SafetyData out;
  const YAML::Node s = root["safety"];
  if (!s.IsDefined()) return out;
  ILOT_RETURN_IF_ERROR(rd.Keys(s, "safety", {"control_points", "stopping", "moving_mass_kg"}));
  const YAML::Node cl = YamlReader::Child(s, "control_points");
  if (!cl.IsSequence() || cl.size() == 0) {
    return rd.Error(cl.IsDefined() ? cl : s, "safety.control_points",
                    "expected a non-empty list of control points");
  }
  for (size_t i = 0; i < cl.size(); ++i) {
    const std::string f = absl::StrCat("safety.control_points[", i, "]");
    ILOT_RETURN_IF_ERROR(rd.Keys(cl[i], f, {"name", "frame", "xyz", "radius"}));
    ControlPoint c;
    ILOT_ASSIGN_OR_RETURN(c.name, rd.String(cl[i], "name", f, std::nullopt));
    for (const ControlPoint& o : out.control_points) {
      if (o.name == c.name) return rd.Error(cl[i]["name"], f + ".name", "duplicate name");
    }
    double frame = 0;
    ILOT_ASSIGN_OR_RETURN(frame, rd.Number(cl[i], "frame", f, std::nullopt));
    c.frame = static_cast<int>(frame);
    if (c.frame < 0 || c.frame > n_joints || c.frame != frame) {
      return rd.Error(cl[i]["frame"], f + ".frame",
                      absl::StrFormat("frame must be an integer in 0..%d", n_joints));
    }
    ILOT_ASSIGN_OR_RETURN(c.p, rd.Vec3(cl[i], "xyz", f, Eigen::Vector3d::Zero()));
    ILOT_ASSIGN_OR_RETURN(c.radius_m, rd.Number(cl[i], "radius", f, std::nullopt));
    if (c.radius_m < 0 || c.radius_m > 1) {
      return rd.Error(cl[i]["radius"], f + ".radius", "must be in [0, 1] m");
    }
    out.control_points.push_back(std::move(c));
  }
  const YAML::Node st = YamlReader::Child(s, "stopping");
  if (!st.IsDefined()) return rd.Error(s, "safety.stopping", "required field is missing");
  ILOT_RETURN_IF_ERROR(rd.Keys(st, "safety.stopping", {"deceleration_mps2", "table"}));
  ILOT_ASSIGN_OR_RETURN(out.deceleration_mps2,
                        rd.Positive(st, "deceleration_mps2", "safety.stopping", std::nullopt));
  if (out.deceleration_mps2 > 100) {
    return rd.Error(st["deceleration_mps2"], "safety.stopping.deceleration_mps2",
                    "must be at most 100 m/s^2");
  }
  const YAML::Node tb = YamlReader::Child(st, "table");
  if (tb.IsDefined()) {
    if (!tb.IsSequence()) return rd.Error(tb, "safety.stopping.table", "expected a list");
    for (size_t i = 0; i < tb.size(); ++i) {
      const std::string f = absl::StrCat("safety.stopping.table[", i, "]");
      ILOT_RETURN_IF_ERROR(rd.Keys(tb[i], f, {"speed_mps", "distance_m", "time_s"}));
      StopSample smp;
      ILOT_ASSIGN_OR_RETURN(smp.speed_mps, rd.Positive(tb[i], "speed_mps", f, std::nullopt));
      ILOT_ASSIGN_OR_RETURN(smp.distance_m, rd.Positive(tb[i], "distance_m", f, std::nullopt));
      ILOT_ASSIGN_OR_RETURN(smp.time_s, rd.Positive(tb[i], "time_s", f, std::nullopt));
      if (!out.stopping_table.empty()) {
        const StopSample& prev = out.stopping_table.back();
        if (smp.speed_mps <= prev.speed_mps || smp.distance_m < prev.distance_m ||
            smp.time_s < prev.time_s) {
          return rd.Error(tb[i], f,
                          "samples must have increasing speeds and non-decreasing distances and "
                          "times");
        }
      }
      out.stopping_table.push_back(smp);
    }
  }
  ILOT_ASSIGN_OR_RETURN(out.moving_mass_kg, rd.Positive(s, "moving_mass_kg", "safety", 10.0));
  return out;
}

absl::StatusOr<std::vector<Body>> ReadBodies(const YamlReader& rd, const YAML::Node& root,
                                             int n_joints, int n_plan) {
  const YAML::Node bl = root["bodies"];
  if (!bl.IsDefined() || !bl.IsSequence() || bl.size() == 0) {
    return rd.Error(bl.IsDefined() ? bl : root, "bodies", "expected a non-empty list of bodies");
  }
  std::vector<Body> bodies;
  for (size_t i = 0; i < bl.size(); ++i) {
    Body b;
    ILOT_ASSIGN_OR_RETURN(b,
                          ReadBody(rd, bl[i], absl::StrCat("bodies[", i, "]"), n_joints, n_plan));
    bodies.push_back(std::move(b));
  }
  return bodies;
}

}  // namespace yaml

Eigen::Isometry3d Joint::Transform(double q) const {
  const double th = type == JointType::kRevolute ? theta + q : theta;
  const double dd = type == JointType::kPrismatic ? d + q : d;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.rotate(Eigen::AngleAxisd(th, Eigen::Vector3d::UnitZ()));
  T.translate(Eigen::Vector3d(r, 0, dd));
  T.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  return T;
}

Eigen::Isometry3d Joint::FixedPart() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (type == JointType::kPrismatic) {
    T.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
    T.translate(Eigen::Vector3d(r, 0, d));
  } else {
    T.translate(Eigen::Vector3d(r, 0, d));
  }
  T.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  return T;
}

double CSpaceAxis::Center(int i) const {
  const double c = min + (i + 0.5) * step;
  return periodic ? c : std::clamp(c, limit_min, limit_max);
}

absl::StatusOr<Part> Part::Load(const std::string& path) {
  std::string text;
  ILOT_ASSIGN_OR_RETURN(text, util::ReadTextFile(path));
  return Parse(text, path);
}

absl::StatusOr<Part> Part::Parse(const std::string& yaml_text, const std::string& source) {
  return util::ReadYaml<Part>(
      yaml_text, source, [](const YamlReader& rd, const YAML::Node& root) -> absl::StatusOr<Part> {
        ILOT_RETURN_IF_ERROR(rd.Keys(root, "part", {"name", "shapes"}));
        Part p;
        ILOT_ASSIGN_OR_RETURN(p.name, rd.String(root, "name", "part", std::nullopt));
        ILOT_ASSIGN_OR_RETURN(p.shapes, yaml::ReadShapes(rd, root, "part"));
        return p;
      });
}

absl::StatusOr<RobotModel> RobotModel::Load(const std::string& path) {
  std::string text;
  ILOT_ASSIGN_OR_RETURN(text, util::ReadTextFile(path));
  return Parse(text, path);
}

absl::StatusOr<RobotModel> RobotModel::Parse(const std::string& yaml_text,
                                             const std::string& source) {
  return util::ReadYaml<RobotModel>(
      yaml_text, source,
      [](const YamlReader& rd, const YAML::Node& root) -> absl::StatusOr<RobotModel> {
        ILOT_RETURN_IF_ERROR(rd.Keys(root, "robot",
                                     {"name", "base", "flange", "joints", "cspace", "wrist",
                                      "reference_grid", "bodies", "safety"}));
        RobotModel m;
        ILOT_ASSIGN_OR_RETURN(m.name_, rd.String(root, "name", "robot", std::nullopt));
        ILOT_ASSIGN_OR_RETURN(m.X_W0_, yaml::ReadPose(rd, root, "base", "robot"));
        ILOT_ASSIGN_OR_RETURN(m.X_NF_, yaml::ReadPose(rd, root, "flange", "robot"));
        ILOT_ASSIGN_OR_RETURN(m.joints_, yaml::ReadJoints(rd, root));
        ILOT_ASSIGN_OR_RETURN(m.axes_, yaml::ReadCSpace(rd, root, m.joints_));
        const int n_joints = static_cast<int>(m.joints_.size());
        const int n_plan = static_cast<int>(m.axes_.size());
        yaml::WristSpec wrist;
        ILOT_ASSIGN_OR_RETURN(wrist, yaml::ReadWrist(rd, root, m.joints_, n_plan));
        m.wrist_mode_ = wrist.mode;
        m.rest_ = std::move(wrist.rest);
        m.wrist_center_frame_ = wrist.center_frame;
        m.wrist_center_ = wrist.center;
        ILOT_ASSIGN_OR_RETURN(m.reference_grid_, yaml::ReadReferenceGrid(rd, root));
        ILOT_ASSIGN_OR_RETURN(m.bodies_, yaml::ReadBodies(rd, root, n_joints, n_plan));
        ILOT_ASSIGN_OR_RETURN(m.safety_, yaml::ReadSafety(rd, root, n_joints));
        return m;
      });
}

int64_t RobotModel::CSpaceCells() const {
  int64_t n = 1;
  for (const auto& a : axes_) n *= a.cells;
  return n;
}

std::vector<int> RobotModel::CSpaceDims() const {
  std::vector<int> d;
  for (const auto& a : axes_) d.push_back(a.cells);
  return d;
}

std::vector<double> RobotModel::FullConfig(std::span<const double> q_planning) const {
  std::vector<double> q = rest_;
  for (size_t i = 0; i < q_planning.size() && i < q.size(); ++i) q[i] = q_planning[i];
  return q;
}

std::vector<Eigen::Isometry3d> RobotModel::Forward(std::span<const double> q) const {
  std::vector<Eigen::Isometry3d> X(joints_.size() + 1);
  X[0] = X_W0_;
  for (size_t k = 0; k < joints_.size(); ++k) {
    X[k + 1] = X[k] * joints_[k].Transform(k < q.size() ? q[k] : rest_[k]);
  }
  return X;
}

Eigen::Isometry3d RobotModel::Flange(std::span<const double> q) const {
  return Forward(q).back() * X_NF_;
}

absl::Status RobotModel::Attach(const Part& part) {
  Body b;
  b.name = part.name;
  b.frame = static_cast<int>(joints_.size());
  b.tool = true;
  for (const Shape& s : part.shapes) b.shapes.push_back(s.Transformed(X_NF_));
  bodies_.push_back(b);
  parts_.push_back(part.name);
  const int n_plan = planning_dofs();
  if (b.frame <= n_plan) return absl::OkStatus();
  // Envelope: a sphere about the wrist centre enclosing the part for every pose of the
  // non-planning joints: |c - p| <= max_q |c - o_flange(q)| + max over the part of |p - o|.
  double part_radius = 0;
  for (const Shape& s : part.shapes)
    part_radius = std::max(part_radius, s.BoundingRadiusAboutOrigin());
  double reach = 0;
  // Deterministic sweep of the non-planning joints (5 values each, plus mid-points).
  const int free_joints = static_cast<int>(joints_.size()) - n_plan;
  const int samples_per = 9;
  int64_t combos = 1;
  for (int i = 0; i < free_joints; ++i) combos *= samples_per;
  std::vector<double> q = rest_;
  for (int64_t c = 0; c < combos; ++c) {
    int64_t rem = c;
    for (int i = 0; i < free_joints; ++i) {
      const Joint& j = joints_[n_plan + i];
      q[n_plan + i] =
          j.min + (j.max - j.min) * static_cast<double>(rem % samples_per) / (samples_per - 1);
      rem /= samples_per;
    }
    const auto X = Forward(q);
    const Eigen::Vector3d c_W = X[wrist_center_frame_] * wrist_center_;
    const Eigen::Vector3d o_W = (X.back() * X_NF_).translation();
    reach = std::max(reach, (c_W - o_W).norm());
  }
  Body env;
  env.name = part.name + "-envelope";
  env.frame = wrist_center_frame_;
  env.envelope = true;
  env.tool = true;
  env.shapes.push_back(Shape::Sphere(wrist_center_, reach * 1.02 + part_radius + 0.005));
  bodies_.push_back(env);
  return absl::OkStatus();
}

std::vector<std::vector<Shape>> RobotModel::PlanningShapes(bool robot, bool tools) const {
  const int n_plan = planning_dofs();
  std::vector<std::vector<Shape>> out(static_cast<size_t>(n_plan) + 1);
  for (const Body& b : bodies_) {
    if (b.tool ? !tools : !robot) continue;
    if (b.frame <= n_plan) {
      const bool use = !b.envelope || wrist_mode_ == WristMode::kEnvelope;
      if (!use) continue;
      for (const Shape& s : b.shapes) out[b.frame].push_back(s);
      continue;
    }
    if (wrist_mode_ != WristMode::kFixed) continue;  // enclosed by an envelope body
    // Fixed mode: carry the body rigidly into the last planning frame.
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    for (int k = n_plan; k < b.frame; ++k) X = X * joints_[k].Transform(rest_[k]);
    for (const Shape& s : b.shapes) out[n_plan].push_back(s.Transformed(X));
  }
  return out;
}

std::vector<double> RobotModel::CellCentreConfig(std::span<const double> q) const {
  std::vector<double> out(q.begin(), q.end());
  for (const CSpaceAxis& ax : axes_) {
    const auto j = static_cast<size_t>(ax.joint);
    int i = static_cast<int>(std::floor((out[j] - ax.min) / ax.step));
    i = ax.periodic ? ((i % ax.cells) + ax.cells) % ax.cells : std::clamp(i, 0, ax.cells - 1);
    out[j] = ax.Center(i);
  }
  return out;
}

std::vector<Shape> RobotModel::PlanningWorldShapes(std::span<const double> q, bool robot,
                                                   bool tools) const {
  const auto X = Forward(q);
  const std::vector<std::vector<Shape>> per_frame = PlanningShapes(robot, tools);
  std::vector<Shape> out;
  for (size_t k = 0; k < per_frame.size(); ++k) {
    for (const Shape& s : per_frame[k]) out.push_back(s.Transformed(X[k]));
  }
  return out;
}

std::vector<Shape> RobotModel::WorldShapes(std::span<const double> q) const {
  const auto X = Forward(q);
  std::vector<Shape> out;
  for (const Body& b : bodies_) {
    if (b.envelope) continue;
    for (const Shape& s : b.shapes) out.push_back(s.Transformed(X[b.frame]));
  }
  return out;
}

std::string RobotModel::CanonicalText() const {
  std::string out = absl::StrCat("robot ", name_, "\nmode ",
                                 wrist_mode_ == WristMode::kFixed ? "fixed" : "envelope", "\n");
  auto pose = [&](const char* tag, const Eigen::Isometry3d& X) {
    absl::StrAppend(&out, tag);
    for (int i = 0; i < 12; ++i) absl::StrAppendFormat(&out, " %.17g", X.matrix()(i % 3, i / 3));
    out += "\n";
  };
  pose("base", X_W0_);
  pose("flange", X_NF_);
  for (size_t k = 0; k < joints_.size(); ++k) {
    const Joint& j = joints_[k];
    absl::StrAppendFormat(
        &out, "joint %s %d d=%.17g th=%.17g r=%.17g al=%.17g [%.17g,%.17g] rest=%.17g\n", j.name,
        static_cast<int>(j.type), j.d, j.theta, j.r, j.alpha, j.min, j.max, rest_[k]);
  }
  for (const auto& a : axes_) {
    absl::StrAppendFormat(&out, "axis %d min=%.17g step=%.17g n=%d p=%d\n", a.joint, a.min, a.step,
                          a.cells, a.periodic ? 1 : 0);
  }
  for (const Body& b : bodies_) {
    absl::StrAppendFormat(&out, "body %s frame=%d env=%d tool=%d\n", b.name, b.frame,
                          b.envelope ? 1 : 0, b.tool ? 1 : 0);
    for (const Shape& s : b.shapes) AppendShape(out, s);
  }
  return out;
}

}  // namespace ilot::robot
