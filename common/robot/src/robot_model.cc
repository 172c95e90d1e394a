#include "ilot/robot/robot_model.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::robot {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int64_t kMaxCSpaceCells = int64_t{1} << 27;
constexpr int kMaxAxisCells = 256;

using Reader = util::YamlReader;
#define ILOT_ASSIGN ILOT_ASSIGN_OR_RETURN

Eigen::Matrix3d RpyDeg(const Eigen::Vector3d& rpy_deg) {
  return (Eigen::AngleAxisd(rpy_deg.z() * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy_deg.y() * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy_deg.x() * kDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

absl::StatusOr<Eigen::Isometry3d> ReadPose(const Reader& rd, const YAML::Node& parent,
                                           const std::string& key, const std::string& field) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const YAML::Node n = parent[key];
  if (!n.IsDefined()) return X;
  if (!n.IsMap()) return rd.Error(n, field + "." + key, "expected a map {xyz, rpy_deg}");
  Eigen::Vector3d xyz, rpy;
  ILOT_ASSIGN(xyz, rd.Vec3(n, "xyz", field + "." + key, Eigen::Vector3d::Zero()));
  ILOT_ASSIGN(rpy, rd.Vec3(n, "rpy_deg", field + "." + key, Eigen::Vector3d::Zero()));
  X.translation() = xyz;
  X.linear() = RpyDeg(rpy);
  return X;
}

absl::StatusOr<Shape> ReadShape(const Reader& rd, const YAML::Node& n, const std::string& field) {
  if (!n.IsMap()) return rd.Error(n, field, "expected a map with a 'type'");
  std::string type;
  ILOT_ASSIGN(type, rd.String(n, "type", field, std::nullopt));
  auto positive = [&](double v, const std::string& key) -> absl::Status {
    if (v < 0) return rd.Error(n[key], field + "." + key, absl::StrCat("negative ", key, " ", v));
    if (v == 0) return rd.Error(n[key], field + "." + key, absl::StrCat(key, " must be > 0"));
    return absl::OkStatus();
  };
  if (type == "sphere") {
    Eigen::Vector3d c;
    double r = 0;
    ILOT_ASSIGN(c, rd.Vec3(n, "center", field, std::nullopt));
    ILOT_ASSIGN(r, rd.Number(n, "radius", field, std::nullopt));
    if (auto st = positive(r, "radius"); !st.ok()) return st;
    return Shape::Sphere(c, r);
  }
  if (type == "capsule" || type == "cylinder") {
    Eigen::Vector3d a, b;
    double r = 0;
    ILOT_ASSIGN(a, rd.Vec3(n, "a", field, std::nullopt));
    ILOT_ASSIGN(b, rd.Vec3(n, "b", field, std::nullopt));
    ILOT_ASSIGN(r, rd.Number(n, "radius", field, std::nullopt));
    if (auto st = positive(r, "radius"); !st.ok()) return st;
    if (type == "cylinder" && (a - b).norm() <= 0) {
      return rd.Error(n, field, "cylinder axis ends a and b coincide");
    }
    return type == "capsule" ? Shape::Capsule(a, b, r) : Shape::Cylinder(a, b, r);
  }
  if (type == "box") {
    Eigen::Vector3d c, half, rpy;
    ILOT_ASSIGN(c, rd.Vec3(n, "center", field, std::nullopt));
    ILOT_ASSIGN(half, rd.Vec3(n, "half", field, std::nullopt));
    ILOT_ASSIGN(rpy, rd.Vec3(n, "rpy_deg", field, Eigen::Vector3d::Zero()));
    for (int i = 0; i < 3; ++i) {
      if (half[i] <= 0) {
        return rd.Error(n["half"], field + ".half",
                        absl::StrCat("half extents must be > 0, got ", half[i]));
      }
    }
    return Shape::Box(c, half, RpyDeg(rpy));
  }
  return rd.Error(n["type"], field + ".type",
                  absl::StrCat("unknown shape '", type, "' (sphere, capsule, cylinder, box)"));
}

absl::StatusOr<std::vector<Shape>> ReadShapes(const Reader& rd, const YAML::Node& parent,
                                              const std::string& field) {
  const YAML::Node list = parent["shapes"];
  if (!list.IsDefined() || !list.IsSequence() || list.size() == 0) {
    return rd.Error(list.IsDefined() ? list : parent, field + ".shapes",
                    "expected a non-empty list of shapes");
  }
  std::vector<Shape> shapes;
  for (size_t i = 0; i < list.size(); ++i) {
    Shape s;
    ILOT_ASSIGN(s, ReadShape(rd, list[i], absl::StrCat(field, ".shapes[", i, "]")));
    shapes.push_back(s);
  }
  return shapes;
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
  ILOT_ASSIGN(text, util::ReadTextFile(path));
  return Parse(text, path);
}

absl::StatusOr<Part> Part::Parse(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  ILOT_ASSIGN(root, util::ParseYamlMap(yaml_text, source));
  Reader rd(source);
  Part p;
  ILOT_ASSIGN(p.name, rd.String(root, "name", "part", std::nullopt));
  ILOT_ASSIGN(p.shapes, ReadShapes(rd, root, "part"));
  return p;
}

absl::StatusOr<RobotModel> RobotModel::Load(const std::string& path) {
  std::string text;
  ILOT_ASSIGN(text, util::ReadTextFile(path));
  return Parse(text, path);
}

absl::StatusOr<RobotModel> RobotModel::Parse(const std::string& yaml_text,
                                             const std::string& source) {
  YAML::Node root;
  ILOT_ASSIGN(root, util::ParseYamlMap(yaml_text, source));
  Reader rd(source);
  RobotModel m;
  ILOT_ASSIGN(m.name_, rd.String(root, "name", "robot", std::nullopt));
  ILOT_ASSIGN(m.X_W0_, ReadPose(rd, root, "base", "robot"));
  ILOT_ASSIGN(m.X_NF_, ReadPose(rd, root, "flange", "robot"));

  // Joints.
  const YAML::Node jl = root["joints"];
  if (!jl.IsDefined() || !jl.IsSequence() || jl.size() == 0) {
    return rd.Error(jl.IsDefined() ? jl : root, "joints", "expected a non-empty list of joints");
  }
  std::map<std::string, int> by_name;
  for (size_t i = 0; i < jl.size(); ++i) {
    const YAML::Node n = jl[i];
    const std::string f = absl::StrCat("joints[", i, "]");
    Joint j;
    ILOT_ASSIGN(j.name, rd.String(n, "name", f, std::nullopt));
    std::string type;
    ILOT_ASSIGN(type, rd.String(n, "type", f, "revolute"));
    if (type == "revolute") {
      j.type = JointType::kRevolute;
    } else if (type == "prismatic") {
      j.type = JointType::kPrismatic;
    } else {
      return rd.Error(n["type"], f + ".type",
                      absl::StrCat("unknown joint type '", type, "' (revolute, prismatic)"));
    }
    ILOT_ASSIGN(j.d, rd.Number(n, "d", f, 0.0));
    ILOT_ASSIGN(j.r, rd.Number(n, "r", f, 0.0));
    double theta_deg = 0, alpha_deg = 0;
    ILOT_ASSIGN(theta_deg, rd.Number(n, "theta_deg", f, 0.0));
    ILOT_ASSIGN(alpha_deg, rd.Number(n, "alpha_deg", f, 0.0));
    j.theta = theta_deg * kDeg;
    j.alpha = alpha_deg * kDeg;
    if (j.type == JointType::kRevolute) {
      double lo = 0, hi = 0;
      ILOT_ASSIGN(lo, rd.Number(n, "min_deg", f, std::nullopt));
      ILOT_ASSIGN(hi, rd.Number(n, "max_deg", f, std::nullopt));
      j.min = lo * kDeg;
      j.max = hi * kDeg;
    } else {
      ILOT_ASSIGN(j.min, rd.Number(n, "min", f, std::nullopt));
      ILOT_ASSIGN(j.max, rd.Number(n, "max", f, std::nullopt));
    }
    if (j.min > j.max) {
      return rd.Error(n, f, absl::StrFormat("limits min > max (%g > %g)", j.min, j.max));
    }
    if (by_name.count(j.name) != 0) {
      return rd.Error(n["name"], f + ".name", absl::StrCat("duplicate joint name '", j.name, "'"));
    }
    by_name[j.name] = static_cast<int>(i);
    m.joints_.push_back(j);
  }
  const int n_joints = static_cast<int>(m.joints_.size());

  // C-space.
  const YAML::Node cs = root["cspace"];
  if (!cs.IsDefined() || !cs.IsMap()) return rd.Error(root, "cspace", "required map is missing");
  const YAML::Node cj = cs["joints"];
  if (!cj.IsDefined() || !cj.IsSequence() || cj.size() == 0) {
    return rd.Error(cj.IsDefined() ? cj : cs, "cspace.joints", "expected a non-empty list");
  }
  const YAML::Node steps = cs["step"];
  if (!steps.IsDefined() || !steps.IsSequence() || steps.size() != cj.size()) {
    return rd.Error(steps.IsDefined() ? steps : cs, "cspace.step",
                    absl::StrCat("expected one step per C-space joint (", cj.size(),
                                 "): degrees for revolute, metres for prismatic"));
  }
  std::vector<std::string> periodic;
  if (cs["periodic"].IsDefined()) {
    if (!cs["periodic"].IsSequence()) {
      return rd.Error(cs["periodic"], "cspace.periodic", "expected a list of joint names");
    }
    for (const auto& p : cs["periodic"]) periodic.push_back(p.as<std::string>());
  }
  int64_t total = 1;
  for (size_t i = 0; i < cj.size(); ++i) {
    const std::string f = absl::StrCat("cspace.joints[", i, "]");
    const std::string jn = cj[i].as<std::string>();
    if (by_name.count(jn) == 0) return rd.Error(cj[i], f, absl::StrCat("unknown joint '", jn, "'"));
    if (by_name[jn] != static_cast<int>(i)) {
      return rd.Error(cj[i], f,
                      "C-space joints must be the first joints of the chain, in chain order");
    }
    const Joint& j = m.joints_[i];
    double step = 0;
    try {
      step = steps[i].as<double>();
    } catch (const YAML::Exception&) {
      return rd.Error(steps[i], absl::StrCat("cspace.step[", i, "]"), "expected a number");
    }
    if (!(step > 0)) {
      return rd.Error(steps[i], absl::StrCat("cspace.step[", i, "]"),
                      absl::StrCat("resolution must be > 0, got ", step));
    }
    CSpaceAxis ax;
    ax.joint = static_cast<int>(i);
    ax.step = j.type == JointType::kRevolute ? step * kDeg : step;
    ax.limit_min = j.min;
    ax.limit_max = j.max;
    ax.periodic = std::find(periodic.begin(), periodic.end(), jn) != periodic.end();
    if (ax.periodic) {
      if (j.type != JointType::kRevolute) {
        return rd.Error(cs["periodic"], "cspace.periodic", jn + " is prismatic: cannot wrap");
      }
      const double turns = 2 * std::numbers::pi / ax.step;
      ax.cells = static_cast<int>(std::lround(turns));
      if (std::abs(turns - ax.cells) > 1e-6) {
        return rd.Error(steps[i], absl::StrCat("cspace.step[", i, "]"),
                        "a periodic axis needs a step that divides 360 degrees");
      }
      ax.min = -std::numbers::pi;
    } else {
      ax.min = j.min;
      ax.cells = std::max(1, static_cast<int>(std::ceil((j.max - j.min) / ax.step - 1e-9)));
    }
    if (ax.cells > kMaxAxisCells) {
      return rd.Error(
          steps[i], absl::StrCat("cspace.step[", i, "]"),
          absl::StrFormat("%d cells on %s: at most %d per axis", ax.cells, jn, kMaxAxisCells));
    }
    total *= ax.cells;
    if (total > kMaxCSpaceCells) {
      return rd.Error(
          cs, "cspace",
          absl::StrFormat("C-space too large for memory: more than %d cells", kMaxCSpaceCells));
    }
    m.axes_.push_back(ax);
  }
  const int n_plan = static_cast<int>(m.axes_.size());

  // Non-planning joints.
  m.rest_.assign(static_cast<size_t>(n_joints), 0.0);
  for (int k = 0; k < n_joints; ++k) {
    m.rest_[k] = std::clamp(0.0, m.joints_[k].min, m.joints_[k].max);
  }
  const YAML::Node wr = root["wrist"];
  std::string mode = "envelope";
  if (wr.IsDefined()) {
    ILOT_ASSIGN(mode, rd.String(wr, "mode", "wrist", "envelope"));
  }
  if (mode == "envelope") {
    m.wrist_mode_ = WristMode::kEnvelope;
  } else if (mode == "fixed") {
    m.wrist_mode_ = WristMode::kFixed;
  } else {
    return rd.Error(wr["mode"], "wrist.mode", "expected 'envelope' or 'fixed'");
  }
  if (wr.IsDefined() && wr["fixed"].IsDefined()) {
    const YAML::Node fx = wr["fixed"];
    if (!fx.IsMap()) return rd.Error(fx, "wrist.fixed", "expected a map joint -> value");
    for (const auto& kv : fx) {
      const std::string jn = kv.first.as<std::string>();
      if (by_name.count(jn) == 0 || by_name[jn] < n_plan) {
        return rd.Error(kv.first, "wrist.fixed",
                        absl::StrCat("'", jn, "' is not a non-planning joint"));
      }
      const Joint& j = m.joints_[by_name[jn]];
      double v = kv.second.as<double>();
      if (j.type == JointType::kRevolute) v *= kDeg;
      if (v < j.min || v > j.max) {
        return rd.Error(kv.second, "wrist.fixed." + jn, "value outside the joint limits");
      }
      m.rest_[by_name[jn]] = v;
    }
  }
  if (wr.IsDefined() && wr["center"].IsDefined()) {
    double frame = 0;
    ILOT_ASSIGN(frame, rd.Number(wr["center"], "frame", "wrist.center", std::nullopt));
    m.wrist_center_frame_ = static_cast<int>(frame);
    if (m.wrist_center_frame_ < 0 || m.wrist_center_frame_ > n_plan) {
      return rd.Error(wr["center"], "wrist.center.frame", "must be a planning frame 0..N");
    }
    ILOT_ASSIGN(m.wrist_center_, rd.Vec3(wr["center"], "xyz", "wrist.center", std::nullopt));
  } else {
    m.wrist_center_frame_ = n_plan;
  }

  if (const YAML::Node g = root["reference_grid"]; g.IsDefined()) {
    grid::WorkspaceGrid wg;
    ILOT_ASSIGN(wg.origin, rd.Vec3(g, "origin", "reference_grid", std::nullopt));
    ILOT_ASSIGN(wg.cell, rd.Number(g, "cell", "reference_grid", std::nullopt));
    if (!(wg.cell > 0)) return rd.Error(g["cell"], "reference_grid.cell", "must be > 0");
    const YAML::Node d = g["dims"];
    if (!d.IsSequence() || d.size() != 3) {
      return rd.Error(d.IsDefined() ? d : g, "reference_grid.dims", "expected 3 integers");
    }
    for (int i = 0; i < 3; ++i) {
      wg.dims[i] = d[i].as<int>();
      if (wg.dims[i] <= 0) return rd.Error(d[i], "reference_grid.dims", "must be > 0");
    }
    m.reference_grid_ = wg;
  }

  // Bodies.
  const YAML::Node bl = root["bodies"];
  if (!bl.IsDefined() || !bl.IsSequence() || bl.size() == 0) {
    return rd.Error(bl.IsDefined() ? bl : root, "bodies", "expected a non-empty list of bodies");
  }
  for (size_t i = 0; i < bl.size(); ++i) {
    const YAML::Node n = bl[i];
    const std::string f = absl::StrCat("bodies[", i, "]");
    Body b;
    ILOT_ASSIGN(b.name, rd.String(n, "name", f, std::nullopt));
    double frame = 0;
    ILOT_ASSIGN(frame, rd.Number(n, "frame", f, std::nullopt));
    b.frame = static_cast<int>(frame);
    if (b.frame < 0 || b.frame > n_joints || b.frame != frame) {
      return rd.Error(n["frame"], f + ".frame",
                      absl::StrFormat("frame must be an integer in 0..%d", n_joints));
    }
    b.envelope = n["envelope"].IsDefined() && n["envelope"].as<bool>();
    if (b.envelope && b.frame > n_plan) {
      return rd.Error(n["frame"], f + ".frame", "an envelope body must sit on a planning frame");
    }
    ILOT_ASSIGN(b.shapes, ReadShapes(rd, n, f));
    m.bodies_.push_back(std::move(b));
  }
  return m;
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
