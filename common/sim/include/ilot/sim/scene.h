// A kinematic scene of analytic primitives in the world frame W, for the cell simulator's
// ray-casting sensors and for ground truth (which label occupies a point).
//   ilot::sim::Scene scene;
//   scene.AddBox(X_WB, {0.4, 0.3, 0.2}, Label::kObstacle, {200, 40, 40});
//   std::optional<Hit> hit = scene.Raycast(p_W, dir_W, 5.0);
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <variant>
#include <vector>

namespace ilot::sim {

/// Semantic class of a primitive (ground truth for perception benchmarks).
enum class Label : std::uint8_t { kBackground = 0, kObstacle = 1, kHuman = 2, kRobot = 3 };

struct Rgb {
  std::uint8_t r = 128, g = 128, b = 128;
};

/// Oriented box: centre and orientation X_WB, half extents along the box axes.
struct Box {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Constant(0.5);
};
/// Finite cylinder along the z axis of X_WB, centred at its origin (caps at +-half_height).
struct Cylinder {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  double radius_m = 0.1;
  double half_height_m = 0.5;
};
struct Sphere {
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double radius_m = 0.1;
};
/// Segment a_W-b_W swept by a sphere of radius radius_m.
struct Capsule {
  Eigen::Vector3d a_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_W = Eigen::Vector3d::Zero();
  double radius_m = 0.05;
};

using Shape = std::variant<Box, Cylinder, Sphere, Capsule>;

struct Primitive {
  Shape shape;
  Label label = Label::kObstacle;
  Rgb colour;
  /// Caller-defined object id (e.g. which person a capsule belongs to); -1 if none.
  int object_id = -1;
};

/// Ray hit: distance along the (unit) ray, primitive index, outward unit normal in W.
struct Hit {
  double t_m = 0.0;
  int primitive = -1;
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();
};

/// True when p_W lies inside `shape` grown by inflate_m (boxes grow per axis).
bool Contains(const Shape& shape, const Eigen::Vector3d& p_W, double inflate_m = 0.0);
/// Distance along the unit ray o_W + t d_W to the first entry into `shape`, t in (0, t_max].
std::optional<double> Intersect(const Shape& shape, const Eigen::Vector3d& o_W,
                                const Eigen::Vector3d& d_W, double t_max);
/// Outward unit normal of `shape` at a surface point p_W.
Eigen::Vector3d NormalAt(const Shape& shape, const Eigen::Vector3d& p_W);
/// Bounding sphere (centre, radius) of a shape.
std::pair<Eigen::Vector3d, double> BoundingSphere(const Shape& shape);

/// A list of primitives. Not thread-safe for writes; const methods may run concurrently.
class Scene {
 public:
  int Add(Primitive primitive);
  int AddBox(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& half_extents_m, Label label,
             Rgb colour, int object_id = -1);
  int AddCylinder(const Eigen::Isometry3d& X_WB, double radius_m, double half_height_m, Label label,
                  Rgb colour, int object_id = -1);
  int AddSphere(const Eigen::Vector3d& center_W, double radius_m, Label label, Rgb colour,
                int object_id = -1);
  int AddCapsule(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W, double radius_m,
                 Label label, Rgb colour, int object_id = -1);
  /// Removes every primitive with index >= size (e.g. last frame's people). Cutting into the
  /// static primitives unmarks them.
  void Truncate(std::size_t size);
  /// Marks every primitive added so far as static: neither it nor its copies change them (Add
  /// appends after them), so a camera may render them once and reuse that for every scene with
  /// the same static_id() (a fresh one per call, copied with the scene; 0 when none is marked).
  void MarkStatic();
  std::size_t static_count() const { return static_count_; }
  std::uint64_t static_id() const { return static_id_; }

  const std::vector<Primitive>& primitives() const { return primitives_; }
  std::size_t size() const { return primitives_.size(); }

  /// First hit along the unit ray o_W + t d_W, t in (0, t_max] (brute force, for tests and
  /// single rays; the sensors use their own culled casters).
  std::optional<Hit> Raycast(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W,
                             double t_max) const;
  /// Index of a primitive containing p_W (grown by inflate_m) and having label `label`,
  /// or -1. Pass std::nullopt to accept any label.
  int FindContaining(const Eigen::Vector3d& p_W, std::optional<Label> label,
                     double inflate_m = 0.0) const;

 private:
  std::vector<Primitive> primitives_;
  std::size_t static_count_ = 0;
  std::uint64_t static_id_ = 0;
};

}  // namespace ilot::sim
