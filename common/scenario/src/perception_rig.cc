#include "ilot/scenario/perception_rig.h"

#include <algorithm>
#include <cmath>
#include <iterator>

#include "absl/strings/str_format.h"
#include "ilot/scenario/cell_simulator.h"

namespace ilot::scenario {

std::vector<perception::Capsule> RobotCapsules(const std::vector<robot::Shape>& shapes) {
  std::vector<perception::Capsule> out;
  out.reserve(shapes.size());
  for (const robot::Shape& s : shapes) {
    switch (s.type) {
      case robot::ShapeType::kSphere:
        out.push_back({s.a, s.a, s.radius});
        break;
      case robot::ShapeType::kCapsule:
      case robot::ShapeType::kCylinder:
        out.push_back({s.a, s.b, s.radius});
        break;
      case robot::ShapeType::kBox: {
        // Capsules along the longest axis (half-length l), side by side along the middle one
        // (half-width m), each as thick as the shortest (half-height n): k = ceil(m / n) of
        // radius sqrt(n^2 + (m / k)^2) enclose the box and stick out by at most that radius at
        // its ends (one capsule of radius sqrt(m^2 + n^2) would for a 0.14 x 0.10 link section:
        // 8.6 cm instead of 6.1 cm).
        int l = 0;
        s.half.maxCoeff(&l);
        const int i1 = (l + 1) % 3, i2 = (l + 2) % 3;
        const int mid = s.half[i1] >= s.half[i2] ? i1 : i2, low = mid == i1 ? i2 : i1;
        const double m = s.half[mid], n = s.half[low];
        const int k = n > 0.0 ? std::clamp(static_cast<int>(std::ceil(m / n - 1e-9)), 1, 4) : 1;
        const double step = m / k;
        const double radius = std::sqrt(n * n + step * step);
        const Eigen::Vector3d axis = s.rotation.col(l) * s.half[l];
        for (int q = 0; q < k; ++q) {
          const Eigen::Vector3d c = s.a + s.rotation.col(mid) * (-m + (2 * q + 1) * step);
          out.push_back({c - axis, c + axis, radius});
        }
        break;
      }
    }
  }
  return out;
}

std::vector<std::uint32_t> BackgroundCells(const Scenario& sc, const grid::WorkspaceGrid& spec,
                                           double inflate_cells, bool robot_body) {
  sim::Scene bg;
  for (const Solid& s : sc.background) {
    if (s.robot_body == robot_body) bg.Add({s.shape, sim::Label::kBackground, s.colour, -1});
  }
  if (bg.size() == 0) return {};
  std::vector<std::uint32_t> cells;
  const double inflate = inflate_cells * spec.cell_m;
  const Eigen::Isometry3d X_W0 = sc.X_W0();
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    if (bg.FindContaining(X_W0 * spec.Center(c), sim::Label::kBackground, inflate) >= 0) {
      cells.push_back(c);
    }
  }
  return cells;
}

std::vector<std::uint32_t> RobotFixedCells(const Scenario& sc, const grid::WorkspaceGrid& spec) {
  const std::vector<robot::Shape> fixed = sc.robot.PlanningShapes(true, true)[0];
  const double radius = 0.5 * std::sqrt(3.0) * spec.cell_m;  // as lut::CellProjector tests a cell
  std::vector<std::uint32_t> cells;
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    const Eigen::Vector3d p = spec.Center(c);
    if (std::any_of(fixed.begin(), fixed.end(), [&](const robot::Shape& f) {
          return robot::DistanceToPoint(f, p) <= radius;
        })) {
      cells.push_back(c);
    }
  }
  return cells;
}

std::vector<perception::Capsule> HumanCapsules0(const Scenario& scenario,
                                                const GroundTruth& truth) {
  const Eigen::Isometry3d X_0W = scenario.X_W0().inverse();
  std::vector<perception::Capsule> out;
  for (const PersonTruth& p : truth.people) {
    for (const sim::Capsule& c : p.capsules_W)
      out.push_back({X_0W * c.a_W, X_0W * c.b_W, c.radius_m});
  }
  return out;
}

PerceptionRig::PerceptionRig(const Scenario& scenario, perception::GridParams params)
    : scenario_(scenario),
      X_W0_(scenario.X_W0()),
      X_0W_(X_W0_.inverse()),
      grid_(std::make_unique<perception::SemanticGrid>(scenario.grid, params)) {}

std::vector<perception::Capsule> RobotCSpaceCapsules0(const Scenario& scenario,
                                                      const grid::WorkspaceGrid& spec,
                                                      std::span<const double> q) {
  const robot::RobotModel& robot = scenario.robot;
  std::vector<robot::Shape> shapes = robot.PlanningWorldShapes(robot.CellCentreConfig(q));
  const Eigen::Isometry3d X_0R = robot.X_W0().inverse();
  for (auto& s : shapes) s = s.Transformed(X_0R);
  std::vector<perception::Capsule> out = RobotCapsules(shapes);
  for (auto& c : out) c.radius_m += spec.CircumRadius();
  return out;
}

absl::StatusOr<std::unique_ptr<PerceptionRig>> PerceptionRig::Create(
    const Scenario& scenario, perception::GridParams params) {
  const Eigen::Isometry3d X_W0 = scenario.X_W0();
  if (X_W0.linear().col(2).z() < 1.0 - 1e-9) {
    return absl::InvalidArgumentError(
        "the perception grid is axis-aligned in the robot base frame, which must stand upright "
        "(rotated about the vertical only): leg detection and the people's height work in its "
        "xy plane");
  }
  // People's height is measured from the floor, at z = -base height in frame 0.
  params.floor_z_m = -X_W0.translation().z();
  std::unique_ptr<PerceptionRig> rig(new PerceptionRig(scenario, params));
  for (const SensorSpec& s : scenario.sensors) {
    switch (s.kind) {
      case sensors::SensorKind::kTof: {
        const auto& K = s.tof.K;
        rig->grid_id_.push_back(
            rig->grid_->AddCamera({K.fx, K.fy, K.cu, K.cv, K.width, K.height,
                                   rig->X_0W_ * s.tof.X_WC, s.tof.max_range_m}));
        break;
      }
      case sensors::SensorKind::kRgb:
        rig->grid_id_.push_back(-1);
        break;
      case sensors::SensorKind::kLidar: {
        const auto& L = s.lidar;
        rig->grid_id_.push_back(
            rig->grid_->AddLidar({rig->X_0W_ * L.X_WL, L.angle_min_rad, L.angle_increment_rad,
                                  L.num_beams(), L.max_range_m}));
        break;
      }
    }
  }
  // The cells touching a solid (centre within half a cell diagonal) are background proper; the
  // rest of the inflation is margin, which a person's cells may take.
  // The robot's own fixed volume (its bodies on frame 0, which no joint moves) is never
  // background: a solid drawn into it (Baxter's torso beside the shoulder column) would touch every
  // configuration (a LUT maps a cell touching a fixed body to the whole C-space) and refuse every
  // plan. MarkRobot labels those cells robot at every update instead.
  std::vector<std::uint32_t> fixed = RobotFixedCells(scenario, rig->grid_->spec());
  {
    const std::vector<std::uint32_t> body =
        BackgroundCells(scenario, rig->grid_->spec(), 0.87, /*robot_body=*/true);
    std::vector<std::uint32_t> both;
    std::set_union(fixed.begin(), fixed.end(), body.begin(), body.end(), std::back_inserter(both));
    fixed = std::move(both);
  }
  auto minus_fixed = [&](std::vector<std::uint32_t> cells) {
    std::vector<std::uint32_t> out;
    std::set_difference(cells.begin(), cells.end(), fixed.begin(), fixed.end(),
                        std::back_inserter(out));
    return out;
  };
  const std::vector<std::uint32_t> bg = minus_fixed(BackgroundCells(scenario, rig->grid_->spec()));
  const std::vector<std::uint32_t> core =
      minus_fixed(BackgroundCells(scenario, rig->grid_->spec(), 0.87));
  std::vector<std::uint32_t> margin;
  std::set_difference(bg.begin(), bg.end(), core.begin(), core.end(), std::back_inserter(margin));
  if (absl::Status st = rig->grid_->SetBackground(bg, margin); !st.ok()) return st;
  if (absl::Status st = rig->grid_->SetFixedRobot(fixed); !st.ok()) return st;
  return rig;
}

absl::StatusOr<std::optional<perception::GridUpdate>> PerceptionRig::Feed(
    const sensors::SensorBundle& bundle) {
  const std::size_t n_sensors = scenario_.sensors.size();
  for (const sensors::SensorFrame& f : bundle.frames) {
    if (f.sensor < 0 || static_cast<std::size_t>(f.sensor) >= n_sensors) {
      return absl::InvalidArgumentError(
          absl::StrFormat("frame for sensor %d: the scenario has %d sensors", f.sensor, n_sensors));
    }
    if (scenario_.sensors[static_cast<std::size_t>(f.sensor)].kind != f.kind) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "frame for sensor %d (%s) has kind %s", f.sensor,
          ToString(scenario_.sensors[static_cast<std::size_t>(f.sensor)].kind), ToString(f.kind)));
    }
  }
  if (bundle.joints && bundle.joints->q.size() != scenario_.robot.joints().size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("joint state with %d values, the robot has %d", bundle.joints->q.size(),
                        scenario_.robot.joints().size()));
  }
  if (bundle.joints) joints_ = bundle.joints;

  perception::FrameInput in;
  in.stamp_ns = bundle.stamp_ns;
  for (const sensors::SensorFrame& f : bundle.frames) {
    const int id = grid_id_[static_cast<std::size_t>(f.sensor)];
    if (f.kind == sensors::SensorKind::kTof) {
      const cv::Mat* bgr = nullptr;
      for (const sensors::SensorFrame& g : bundle.frames) {
        if (g.kind == sensors::SensorKind::kRgb &&
            scenario_.sensors[static_cast<std::size_t>(g.sensor)].registered_to == f.sensor &&
            g.bgr.rows == f.depth.height && g.bgr.cols == f.depth.width) {
          bgr = &g.bgr;
        }
      }
      in.depth.push_back({id, f.depth.depth_m, bgr});
    } else if (f.kind == sensors::SensorKind::kLidar) {
      in.lidar.push_back({id, f.scan.ranges_m});
    }
  }
  if (in.depth.empty() && in.lidar.empty()) return std::optional<perception::GridUpdate>();
  const std::vector<double> q = joints_ ? joints_->q : scenario_.q_initial;
  in.robot_W = RobotCapsules(scenario_.RobotShapes0(q));  // grid frame: base frame 0
  in.robot_cspace_W = RobotCSpaceCapsules0(scenario_, grid_->spec(), q);
  absl::StatusOr<perception::GridUpdate> up = grid_->Update(in);
  if (!up.ok()) return up.status();
  return std::optional<perception::GridUpdate>(*std::move(up));
}

}  // namespace ilot::scenario
