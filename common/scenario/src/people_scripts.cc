#include "ilot/scenario/people_scripts.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "ilot/sim/human.h"

namespace ilot::scenario {
namespace {

using Vec2 = Eigen::Vector2d;

double Heading(const Vec2& from, const Vec2& to) {
  const Vec2 d = to - from;
  return d.norm() > 1e-9 ? std::atan2(d.y(), d.x()) : 0.0;
}

Vec2 Centroid(const std::vector<Vec2>& poly) {
  Vec2 c = Vec2::Zero();
  for (const Vec2& p : poly) c += p;
  return poly.empty() ? c : c / static_cast<double>(poly.size());
}

class Builder {
 public:
  Builder(const Scenario& sc, std::uint64_t seed, const SoakPeopleOptions& o) : o_(o), rng_(seed) {
    base_ = sc.X_W0().translation().head<2>();
    for (const Zone& z : sc.zones) {
      if (z.kind == ZoneKind::kCollaborative) collab_.push_back(&z);
      if (z.kind == ZoneKind::kRobotOnly) robot_only_.push_back(&z);
      if (z.kind == ZoneKind::kHumanOnly) human_only_.push_back(&z);
    }
    // Idle spot direction: towards the human-only zone farthest from the robot, else away from
    // the collaborative zones, else +x.
    Vec2 dir(1, 0);
    double best = -1;
    for (const Zone* z : human_only_) {
      const Vec2 c = Centroid(z->polygon_W);
      if ((c - base_).norm() > best) best = (c - base_).norm(), dir = c - base_;
    }
    if (best < 0 && !collab_.empty()) dir = Centroid(collab_[0]->polygon_W) - base_;
    if (dir.norm() < 1e-6) dir = Vec2(1, 0);
    away_dir_ = dir.normalized();
    if (sc.cycle) {
      for (int s : sc.cycle->stations) {
        const auto& q = sc.stations[static_cast<std::size_t>(s)].q;
        flanges_.push_back((sc.X_W_R * sc.robot.Flange(q)).translation().head<2>());
      }
    }
  }

  double U(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  int Pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }

  bool InRobotOnly(const Vec2& p) const {
    for (const Zone* z : robot_only_) {
      if (sim::InsidePolygon(z->polygon_W, p)) return true;
    }
    return false;
  }

  Vec2 RandomIn(const std::vector<Vec2>& poly) {
    Eigen::AlignedBox2d box;
    for (const Vec2& p : poly) box.extend(p);
    for (int i = 0; i < 200; ++i) {
      const Vec2 p(U(box.min().x(), box.max().x()), U(box.min().y(), box.max().y()));
      if (sim::InsidePolygon(poly, p)) return p;
    }
    return Centroid(poly);
  }

  /// A point on the polygon's boundary (outside robot-only zones), pushed `out_m` outwards.
  Vec2 OnEdge(const std::vector<Vec2>& poly, double out_m) {
    const Vec2 c = Centroid(poly);
    for (int i = 0; i < 100; ++i) {
      const std::size_t k = static_cast<std::size_t>(Pick(static_cast<int>(poly.size())));
      const Vec2 a = poly[k], b = poly[(k + 1) % poly.size()];
      const Vec2 e = a + U(0.1, 0.9) * (b - a);
      const Vec2 d = e - c;
      const Vec2 p = d.norm() > 1e-9 ? Vec2(e + d.normalized() * out_m) : e;
      if (!InRobotOnly(p) && !InRobotOnly(e)) return p;
    }
    return c;
  }

  /// Moves p away from the robot base along the base-p line until it is outside every
  /// robot-only zone and at least min_m from the base.
  Vec2 OutsideRobotOnly(Vec2 p, double min_m) const {
    Vec2 d = p - base_;
    if (d.norm() < 1e-6) d = away_dir_;
    const Vec2 u = d.normalized();
    double r = std::max(d.norm(), min_m);
    while (InRobotOnly(base_ + r * u) && r < 10.0) r += 0.05;
    return base_ + r * u;
  }

  Person Make(int index) {
    Person person;
    person.name = "soak_" + std::to_string(index);
    const std::uint8_t shade = static_cast<std::uint8_t>(60 + 50 * (index % 4));
    person.colour = {shade, 90, static_cast<std::uint8_t>(220 - shade)};
    // Idle spots spread about the away direction.
    const double ang = std::atan2(away_dir_.y(), away_dir_.x()) + U(-0.5, 0.5);
    const Vec2 away = base_ + o_.away_m * Vec2(std::cos(ang), std::sin(ang));
    double t = 0;
    Idle(person, away, U(0.0, o_.idle_max_s), t);
    while (t < o_.duration_s) {
      Episode(person, away, t);
      Idle(person, away, U(o_.idle_min_s, o_.idle_max_s), t);
    }
    return person;
  }

  std::map<std::string, int> episodes;

 private:
  void Idle(Person& p, const Vec2& at, double s, double& t) {
    BehaviourStep st;
    st.type = BehaviourStep::Type::kStandAndReach;
    st.position_W = at;
    st.heading_rad = Heading(at, base_);
    st.period_s = 1e6;
    st.reach_s = 1.0;
    st.reach_max = 0.0;
    st.duration_s = std::max(0.1, s);
    p.script.push_back(st);
    t += st.duration_s;
  }
  void Walk(Person& p, std::vector<Vec2> pts, double speed, double& t) {
    BehaviourStep st;
    st.type = BehaviourStep::Type::kWalk;
    st.speed_mps = speed;
    double len = 0;
    for (std::size_t i = 1; i < pts.size(); ++i) len += (pts[i] - pts[i - 1]).norm();
    st.final_heading_rad = Heading(pts.back(), base_);
    st.waypoints_W = std::move(pts);
    st.duration_s = std::max(0.05, len / speed);
    p.script.push_back(st);
    t += st.duration_s;
  }
  void Stand(Person& p, const Vec2& at, double s, double reach_max, bool both, double& t) {
    BehaviourStep st;
    st.type = BehaviourStep::Type::kStandAndReach;
    st.position_W = at;
    st.heading_rad = Heading(at, base_);
    st.period_s = U(2.0, 4.0);
    st.reach_s = U(0.8, 0.7 * st.period_s);
    st.reach_max = reach_max;
    st.both_arms = both;
    st.duration_s = s;
    p.script.push_back(st);
    t += s;
  }

  void Episode(Person& p, const Vec2& away, double& t) {
    std::vector<std::string> kinds{"approach"};
    if (!collab_.empty()) kinds.insert(kinds.end(), {"pass_by", "reach", "reach", "wander"});
    if (flanges_.size() >= 2) kinds.insert(kinds.end(), {"stand_in_path", "stand_in_path"});
    if (!robot_only_.empty()) kinds.push_back("robot_only");
    const std::string kind = kinds[static_cast<std::size_t>(Pick(static_cast<int>(kinds.size())))];
    ++episodes[kind];
    const double v = U(0.8, o_.max_speed_mps);
    Vec2 at = away;
    if (kind == "approach") {
      const Vec2 u = (away - base_).normalized();
      at = OutsideRobotOnly(base_ + U(0.5, 1.0) * u, 0.5);
      Walk(p, {away, at}, o_.max_speed_mps, t);
      Stand(p, at, U(2.0, 5.0), 0.0, false, t);
    } else if (kind == "pass_by") {
      const Zone* z = collab_[static_cast<std::size_t>(Pick(static_cast<int>(collab_.size())))];
      const Vec2 a = OnEdge(z->polygon_W, 0.3), b = OnEdge(z->polygon_W, 0.3);
      Walk(p, {away, a, b}, v, t);
      at = b;
    } else if (kind == "reach") {
      const Zone* z = collab_[static_cast<std::size_t>(Pick(static_cast<int>(collab_.size())))];
      at = OnEdge(z->polygon_W, U(0.0, 0.2));
      if ((at - base_).norm() < 0.5) at = OutsideRobotOnly(at, 0.5);
      Walk(p, {away, at}, v, t);
      Stand(p, at, U(4.0, 15.0), U(0.55, 1.0), Pick(2) == 1, t);
    } else if (kind == "stand_in_path") {
      const std::size_t k = static_cast<std::size_t>(Pick(static_cast<int>(flanges_.size())));
      const Vec2 a = flanges_[k], b = flanges_[(k + 1) % flanges_.size()];
      at = OutsideRobotOnly(a + U(0.2, 0.8) * (b - a), 0.45);
      Walk(p, {away, at}, v, t);
      Stand(p, at, U(3.0, 10.0), 0.0, false, t);
    } else if (kind == "wander") {
      const Zone* z = collab_[static_cast<std::size_t>(Pick(static_cast<int>(collab_.size())))];
      // Random targets inside the zone (a polyline, so the episode ends where it is known).
      std::vector<Vec2> pts{away};
      const int n = 3 + Pick(4);
      for (int i = 0; i < n; ++i) pts.push_back(RandomIn(z->polygon_W));
      Walk(p, pts, U(0.5, 1.2), t);
      at = pts.back();
    } else {  // robot_only
      const Zone* z =
          robot_only_[static_cast<std::size_t>(Pick(static_cast<int>(robot_only_.size())))];
      at = RandomIn(z->polygon_W);
      Walk(p, {away, at}, v, t);
      Stand(p, at, U(1.0, 3.0), 0.0, false, t);
    }
    Walk(p, {at, away}, v, t);
  }

  SoakPeopleOptions o_;
  std::mt19937_64 rng_;
  Vec2 base_, away_dir_;
  std::vector<const Zone*> collab_, robot_only_, human_only_;
  std::vector<Vec2> flanges_;
};

}  // namespace

SoakPeople RandomPeople(const Scenario& scenario, std::uint64_t seed,
                        const SoakPeopleOptions& options) {
  Builder b(scenario, seed, options);
  SoakPeople out;
  const int lo = std::max(1, options.min_people);
  const int hi = std::max(lo, options.max_people);
  const int n = lo + b.Pick(hi - lo + 1);
  for (int i = 0; i < n; ++i) out.people.push_back(b.Make(i));
  out.episodes = b.episodes;
  return out;
}

}  // namespace ilot::scenario
