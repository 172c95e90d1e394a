#include "frame_convert.h"

#include <bit>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace ilot::perceptionsvc {
namespace {

static_assert(std::endian::native == std::endian::little,
              "DepthImage.depth_m is little-endian float32; add a byte swap for this host");

Rejection Reject(std::string reason, const std::string& sensor, const std::string& what) {
  return {std::move(reason), absl::StrCat("sensor '", sensor, "': ", what)};
}

const char* DataName(v1::SensorFrame::DataCase c) {
  switch (c) {
    case v1::SensorFrame::kDepth:
      return "depth image";
    case v1::SensorFrame::kRgb:
      return "rgb image";
    case v1::SensorFrame::kScan:
      return "laser scan";
    case v1::SensorFrame::DATA_NOT_SET:
      break;
  }
  return "no data";
}

v1::SensorFrame::DataCase DataOf(sensors::SensorKind kind) {
  switch (kind) {
    case sensors::SensorKind::kTof:
      return v1::SensorFrame::kDepth;
    case sensors::SensorKind::kRgb:
      return v1::SensorFrame::kRgb;
    case sensors::SensorKind::kLidar:
      return v1::SensorFrame::kScan;
  }
  return v1::SensorFrame::DATA_NOT_SET;
}

// Both values finite and equal to within a relative 1e-9 (the wire carries doubles exactly).
bool Same(double a, double b) {
  return std::isfinite(a) && std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b));
}

}  // namespace

int FindSensor(const scenario::Scenario& sc, const std::string& name) {
  for (std::size_t i = 0; i < sc.sensors.size(); ++i) {
    if (sc.sensors[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Checked<sensors::SensorFrame> FrameFromProto(const v1::SensorFrame& msg,
                                             const scenario::Scenario& sc) {
  const std::string& name = msg.sensor();
  const int index = FindSensor(sc, name);
  if (index < 0) return Reject("unknown_sensor", name, "not in scenario " + sc.name);
  const scenario::SensorSpec& spec = sc.sensors[static_cast<std::size_t>(index)];
  if (msg.data_case() != DataOf(spec.kind)) {
    return Reject(msg.data_case() == v1::SensorFrame::DATA_NOT_SET ? "empty" : "wrong_kind", name,
                  absl::StrCat("a ", sensors::ToString(spec.kind), " sensor sent ",
                               DataName(msg.data_case())));
  }
  if (msg.header().source_time_unix_ns() <= 0) {
    return Reject("no_timestamp", name, "source_time_unix_ns must be > 0");
  }
  sensors::SensorFrame f;
  f.sensor = index;
  f.kind = spec.kind;
  f.stamp_ns = msg.header().source_time_unix_ns();
  switch (spec.kind) {
    case sensors::SensorKind::kTof: {
      const v1::DepthImage& d = msg.depth();
      const auto w = static_cast<std::uint32_t>(spec.tof.K.width);
      const auto h = static_cast<std::uint32_t>(spec.tof.K.height);
      if (d.width() != w || d.height() != h ||
          d.depth_m().size() != static_cast<std::size_t>(w) * h * sizeof(float)) {
        return Reject(
            "wrong_size", name,
            absl::StrCat("depth image ", d.width(), "x", d.height(), " with ", d.depth_m().size(),
                         " bytes; the sensor is ", w, "x", h, " float32"));
      }
      f.depth.width = static_cast<int>(w);
      f.depth.height = static_cast<int>(h);
      f.depth.depth_m.resize(static_cast<std::size_t>(w) * h);
      std::memcpy(f.depth.depth_m.data(), d.depth_m().data(), d.depth_m().size());
      for (std::size_t i = 0; i < f.depth.depth_m.size(); ++i) {
        const float z = f.depth.depth_m[i];
        if (!std::isfinite(z) || z < 0.0f) {
          return Reject("non_finite", name, absl::StrCat("pixel ", i, " has depth ", z));
        }
      }
      break;
    }
    case sensors::SensorKind::kRgb: {
      const v1::RgbImage& c = msg.rgb();
      const auto w = static_cast<std::uint32_t>(spec.rgb.K.width);
      const auto h = static_cast<std::uint32_t>(spec.rgb.K.height);
      if (c.width() != w || c.height() != h ||
          c.bgr8().size() != static_cast<std::size_t>(w) * h * 3) {
        return Reject("wrong_size", name,
                      absl::StrCat("rgb image ", c.width(), "x", c.height(), " with ",
                                   c.bgr8().size(), " bytes; the sensor is ", w, "x", h, " BGR8"));
      }
      f.bgr = cv::Mat(static_cast<int>(h), static_cast<int>(w), CV_8UC3);
      std::memcpy(f.bgr.data, c.bgr8().data(), c.bgr8().size());
      break;
    }
    case sensors::SensorKind::kLidar: {
      const v1::LaserScan& s = msg.scan();
      const int beams = spec.lidar.num_beams();
      if (s.ranges_m_size() != beams || !Same(s.angle_min_rad(), spec.lidar.angle_min_rad) ||
          !Same(s.angle_increment_rad(), spec.lidar.angle_increment_rad)) {
        return Reject("wrong_size", name,
                      absl::StrCat("scan of ", s.ranges_m_size(), " beams from ", s.angle_min_rad(),
                                   " rad by ", s.angle_increment_rad(), " rad; the sensor has ",
                                   beams, " from ", spec.lidar.angle_min_rad, " by ",
                                   spec.lidar.angle_increment_rad));
      }
      f.scan.angle_min_rad = s.angle_min_rad();
      f.scan.angle_increment_rad = s.angle_increment_rad();
      f.scan.ranges_m.assign(s.ranges_m().begin(), s.ranges_m().end());
      for (std::size_t i = 0; i < f.scan.ranges_m.size(); ++i) {
        const float r = f.scan.ranges_m[i];
        if (!std::isfinite(r) || r < 0.0f) {
          return Reject("non_finite", name, absl::StrCat("beam ", i, " has range ", r));
        }
      }
      break;
    }
  }
  return f;
}

Checked<sensors::JointState> JointStateFromProto(const v1::JointState& msg,
                                                 const scenario::Scenario& sc) {
  const std::size_t n = sc.robot.joints().size();
  if (static_cast<std::size_t>(msg.positions_rad_or_m_size()) != n) {
    return Rejection{"wrong_size", absl::StrCat("joint state with ", msg.positions_rad_or_m_size(),
                                                " values; the robot has ", n, " joints")};
  }
  if (msg.header().source_time_unix_ns() <= 0) {
    return Rejection{"no_timestamp", "joint state: source_time_unix_ns must be > 0"};
  }
  sensors::JointState js;
  js.stamp_ns = msg.header().source_time_unix_ns();
  js.q.assign(msg.positions_rad_or_m().begin(), msg.positions_rad_or_m().end());
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(js.q[i])) {
      return Rejection{"non_finite", absl::StrCat("joint state: joint ", i, " is ", js.q[i])};
    }
    const robot::Joint& j = sc.robot.joints()[i];
    const double margin = kJointLimitMargin * (j.max - j.min) + 1e-9;
    if (js.q[i] < j.min - margin || js.q[i] > j.max + margin) {
      return Rejection{"out_of_range",
                       absl::StrCat("joint state: joint ", j.name, " = ", js.q[i],
                                    " is outside its limits [", j.min, ", ", j.max, "]")};
    }
  }
  return js;
}

v1::CellLabel ToProto(perception::CellLabel label) {
  switch (label) {
    case perception::CellLabel::kUnknown:
      return v1::CELL_LABEL_UNKNOWN;
    case perception::CellLabel::kFree:
      return v1::CELL_LABEL_FREE;
    case perception::CellLabel::kRobot:
      return v1::CELL_LABEL_ROBOT;
    case perception::CellLabel::kBackground:
      return v1::CELL_LABEL_BACKGROUND;
    case perception::CellLabel::kHuman:
      return v1::CELL_LABEL_HUMAN;
    case perception::CellLabel::kObstacle:
      return v1::CELL_LABEL_OBSTACLE;
  }
  return v1::CELL_LABEL_UNKNOWN;
}

std::string LabelName(perception::CellLabel label) {
  std::string s = v1::CellLabel_Name(ToProto(label)).substr(sizeof("CELL_LABEL_") - 1);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

v1::TrackedPersonState ToProto(const perception::TrackedPerson& person,
                               const Eigen::Isometry3d& X_W0) {
  v1::TrackedPersonState p;
  p.set_id(person.id);
  // Frame 0 is upright (rotated about z only): floor positions map through its xy part.
  const Eigen::Vector3d pos =
      X_W0 * Eigen::Vector3d(person.position_W.x(), person.position_W.y(), 0.0);
  const Eigen::Vector3d vel =
      X_W0.linear() * Eigen::Vector3d(person.velocity_W_mps.x(), person.velocity_W_mps.y(), 0.0);
  p.mutable_position_m()->set_x(pos.x());
  p.mutable_position_m()->set_y(pos.y());
  p.mutable_velocity_mps()->set_x(vel.x());
  p.mutable_velocity_mps()->set_y(vel.y());
  p.set_missed_frames(person.missed_frames);
  p.set_human_cells(person.human_cells);
  return p;
}

}  // namespace ilot::perceptionsvc
