#include "sim_convert.h"

#include <bit>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace ilot::simsvc {

static_assert(std::endian::native == std::endian::little,
              "DepthImage.depth_m is little-endian float32; add a byte swap for this host");

v1::SensorFrame ToProto(const sensors::SensorFrame& frame, const scenario::Scenario& sc,
                        std::int64_t epoch_unix_ns) {
  v1::SensorFrame f;
  f.mutable_header()->set_source_time_unix_ns(epoch_unix_ns + frame.stamp_ns);
  f.set_sensor(sc.sensors[static_cast<std::size_t>(frame.sensor)].name);
  switch (frame.kind) {
    case sensors::SensorKind::kTof: {
      v1::DepthImage* d = f.mutable_depth();
      d->set_width(static_cast<std::uint32_t>(frame.depth.width));
      d->set_height(static_cast<std::uint32_t>(frame.depth.height));
      d->set_depth_m(reinterpret_cast<const char*>(frame.depth.depth_m.data()),
                     frame.depth.depth_m.size() * sizeof(float));
      break;
    }
    case sensors::SensorKind::kRgb: {
      v1::RgbImage* c = f.mutable_rgb();
      const cv::Mat bgr = frame.bgr.isContinuous() ? frame.bgr : frame.bgr.clone();
      c->set_width(static_cast<std::uint32_t>(bgr.cols));
      c->set_height(static_cast<std::uint32_t>(bgr.rows));
      c->set_bgr8(reinterpret_cast<const char*>(bgr.data), bgr.total() * bgr.elemSize());
      break;
    }
    case sensors::SensorKind::kLidar: {
      v1::LaserScan* s = f.mutable_scan();
      s->set_angle_min_rad(frame.scan.angle_min_rad);
      s->set_angle_increment_rad(frame.scan.angle_increment_rad);
      s->mutable_ranges_m()->Assign(frame.scan.ranges_m.begin(), frame.scan.ranges_m.end());
      break;
    }
  }
  return f;
}

v1::JointState ToProto(const sensors::JointState& joints, std::int64_t epoch_unix_ns) {
  v1::JointState j;
  j.mutable_header()->set_source_time_unix_ns(epoch_unix_ns + joints.stamp_ns);
  j.mutable_positions_rad_or_m()->Assign(joints.q.begin(), joints.q.end());
  return j;
}

absl::StatusOr<scenario::JointTrajectory> FromProto(const v1::JointTrajectory& trajectory) {
  scenario::JointTrajectory t;
  t.loop = trajectory.loop();
  for (int i = 0; i < trajectory.waypoints_size(); ++i) {
    const v1::TrajectoryWaypoint& w = trajectory.waypoints(i);
    if (w.qdot_size() != 0 && w.qdot_size() != w.q_size()) {
      return absl::InvalidArgumentError(absl::StrCat("waypoint ", i, ": ", w.qdot_size(),
                                                     " velocities for ", w.q_size(), " joints"));
    }
    for (double v : w.qdot()) {
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(absl::StrCat("waypoint ", i, ": velocity ", v));
      }
    }
    if (!std::isfinite(w.t_s())) {
      return absl::InvalidArgumentError(absl::StrCat("waypoint ", i, ": time ", w.t_s()));
    }
    t.points.push_back({w.t_s(), {w.q().begin(), w.q().end()}});
  }
  return t;
}

v1::TruthSnapshot ToProto(const scenario::GroundTruth& truth, const scenario::Scenario& sc,
                          std::int64_t epoch_unix_ns) {
  v1::TruthSnapshot s;
  s.set_source_time_unix_ns(epoch_unix_ns + truth.stamp_ns);
  s.set_min_human_robot_distance_m(truth.min_human_robot_distance_m);
  s.set_contact(truth.contact);
  s.set_human_in_robot_only_zone(truth.human_in_robot_only_zone);
  for (const scenario::PersonTruth& p : truth.people) {
    v1::PersonTruth* o = s.add_people();
    o->set_person(p.person);
    o->set_name(sc.people[static_cast<std::size_t>(p.person)].name);
    o->mutable_position_m()->set_x(p.pose.position_W.x());
    o->mutable_position_m()->set_y(p.pose.position_W.y());
    o->set_heading_rad(p.pose.heading_rad);
    if (p.zone >= 0) o->set_zone(sc.zones[static_cast<std::size_t>(p.zone)].name);
  }
  return s;
}

}  // namespace ilot::simsvc
