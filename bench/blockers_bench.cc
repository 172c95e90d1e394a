// `ilot-bench blockers [--quick] [--scenario NAME] [--seconds S] [--people] [--robot-margin M]
//                      [--at CONFIG] [--delta D] [--drive CONFIG [--exact]]`: why a robot
// configuration is (or is not) a C-obstacle in the live perceived grid. For each shipped scenario
// and each of its configurations (the initial one, then every station), the simulated cell starts
// with the robot standing at that configuration (--at: at that one for all; nobody in the cell
// unless --people), perception fuses S simulated seconds (default 2, --quick 1), and every
// perceived cell whose label is a C-obstacle (cspace/label_policy.h) and whose LUT runs contain the
// configuration's C-cell is counted, by label. Unknown blockers are split by why nobody sees them:
//   out_of_view      in no ToF camera's frustum and range
//   shadow_robot     every camera that frames it looks at it through robot cells
//   shadow_static    every camera that frames it looks through background or obstacle cells
//   shadow_mixed     hidden from every camera, by robot cells for some, static for others
//   open             some camera has a clear line to it (partly hidden or still ageing)
// with the smallest distance of the blockers to the robot's collision shapes at the
// configuration. One JSON line per configuration:
//   scenario, config, free (no blocker at all), blockers {label: count}, unknown {why: count},
//   min_dist_m {label: m}, plan, fused_s.
// With --at, "plan" is the replanner's status from there to the configuration (--delta, default
// 2 C-cells, the planning service's). BLOCKERS_DEBUG=1 in the environment prints, on stderr, the
// robot's shapes, the nearest human cell, the open unknown blockers and the blockers of each
// axis neighbour of the C-cell.
// --drive CONFIG: after S seconds standing at --at (default: the initial configuration), the
// robot drives to CONFIG as the live cell drives it (every fused update projected with the
// product's label policy and replanned from the measured joints, trajectories to the simulator at
// once; no safety monitor), for at most 40 s; every change of the replan outcome is printed on
// stderr with the blockers of the robot's and the goal's C-cells, and one JSON line says whether
// the mission executor's tolerance (0.02 rad) was reached: scenario, drive_to, reached,
// reached_s, replans, outcomes {status: count}, exact. --exact: the replanner gets the exact
// checker on the perceived grid, as the planning service with --perception does.
// The LUT is out/luts/<robot>.lut (or <robot>-<scenario>.lut), built when missing.
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/cspace/cspace_projection.h"
#include "ilot/cspace/label_policy.h"
#include "ilot/cspace/run_source.h"
#include "ilot/lut/lut_file.h"
#include "ilot/planning/exact_check.h"
#include "ilot/replan/replanner.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/scenario/perception_rig.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"
#include "ilot/util/large_buffers.h"
#include "scenario_lut.h"

namespace {

using ilot::perception::CellLabel;
using ilot::scenario::Scenario;

double SegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                       const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

/// Why an unknown cell is unseen: 0 out_of_view, 1 shadow_robot, 2 shadow_static, 3 mixed, 4 open.
int WhyUnseen(const ilot::perception::SemanticGrid& grid,
              const std::vector<Eigen::Isometry3d>& X_0C,
              const std::vector<ilot::sim::DepthCameraConfig>& cams, uint32_t cell) {
  const auto& spec = grid.spec();
  const Eigen::Vector3d p = spec.Center(cell);
  bool framed = false, by_robot = false, by_static = false;
  for (size_t k = 0; k < cams.size(); ++k) {
    const Eigen::Vector3d p_C = X_0C[k].inverse() * p;
    const auto& K = cams[k].K;
    if (p_C.z() < 0.1 || p_C.norm() > cams[k].max_range_m) continue;
    const double u = K.fx * p_C.x() / p_C.z() + K.cu, v = K.fy * p_C.y() / p_C.z() + K.cv;
    if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
    framed = true;
    // March from the camera to the cell; the first occupied (non-free, non-unknown) cell hides it.
    const Eigen::Vector3d o = X_0C[k].translation();
    const double len = (p - o).norm(), step = spec.cell_m * 0.25;
    int hidden = 0;  // 0 clear, 1 robot, 2 static
    for (double s = 0; s + spec.cell_m < len && !hidden; s += step) {
      const Eigen::Vector3d x = o + (p - o) * (s / len);
      const std::optional<int64_t> c = spec.CellOf(x);
      if (!c || static_cast<uint32_t>(*c) == cell) continue;
      switch (grid.label(static_cast<uint32_t>(*c))) {
        case CellLabel::kRobot:
          hidden = 1;
          break;
        case CellLabel::kBackground:
        case CellLabel::kObstacle:
        case CellLabel::kHuman:
          hidden = 2;
          break;
        default:
          break;
      }
    }
    if (!hidden) return 4;
    (hidden == 1 ? by_robot : by_static) = true;
  }
  if (!framed) return 0;
  return by_robot && by_static ? 3 : by_robot ? 1 : 2;
}

/// The perceived cells that make C-cell `target` a C-obstacle: counts by label, the smallest
/// distance of each label's cells to the robot's `shapes`, and why the unknown ones are unseen.
struct Blockers {
  std::map<std::string, int> by_label;
  std::map<std::string, double> min_dist;
  std::array<int, 5> why{};
  [[nodiscard]] std::string Labels() const {
    std::string out;
    for (const auto& [l, n] : by_label)
      absl::StrAppend(&out, out.empty() ? "" : ",", "\"", l, "\":", n);
    return out;
  }
};

absl::StatusOr<Blockers> CountBlockers(const ilot::perception::SemanticGrid& grid,
                                       ilot::cspace::RunSource& src, int64_t target,
                                       const std::vector<ilot::perception::Capsule>& shapes,
                                       const std::vector<Eigen::Isometry3d>& X_0C,
                                       const std::vector<ilot::sim::DepthCameraConfig>& cams,
                                       const Eigen::Isometry3d& X_W0, const std::string& config) {
  Blockers out;
  for (uint32_t c = 0; c < grid.spec().Cells(); ++c) {
    const CellLabel l = grid.label(c);
    auto pl = ilot::cspace::ProjectionLabel(static_cast<uint8_t>(l));
    if (!pl.ok()) return pl.status();
    if (*pl == ilot::cspace::Label::kFree) continue;
    bool hit = false;
    if (auto st = src.ForEachRun(c,
                                 [&](uint32_t start, uint32_t len) {
                                   hit |= target >= start && target < int64_t{start} + len;
                                 });
        !st.ok())
      return st;
    if (!hit) continue;
    const std::string ln = ilot::perception::ToString(l);
    ++out.by_label[ln];
    double d = std::numeric_limits<double>::infinity();
    for (const auto& cap : shapes)
      d = std::min(d, SegmentDistance(grid.spec().Center(c), cap.a_W, cap.b_W) - cap.radius_m);
    auto [it, fresh] = out.min_dist.try_emplace(ln, d);
    if (!fresh) it->second = std::min(it->second, d);
    if (l == CellLabel::kUnknown) {
      const int w = WhyUnseen(grid, X_0C, cams, c);
      ++out.why[static_cast<size_t>(w)];
      if (getenv("BLOCKERS_DEBUG") && w == 4) {
        const Eigen::Vector3d pw = X_W0 * grid.spec().Center(c);
        std::fprintf(stderr, "open %s %.3f %.3f %.3f occ %.2f know %.2f\n", config.c_str(), pw.x(),
                     pw.y(), pw.z(), double{grid.occupancy(c)}, double{grid.knowledge(c)});
      }
    }
  }
  return out;
}

/// The perceived grid into the replanner's C-space as the cspace service projects it (the
/// product's label policy); `labels` gets the projection label of every cell.
absl::Status ProjectInto(const ilot::perception::SemanticGrid& grid,
                         ilot::cspace::CSpaceProjection& proj, ilot::replan::Replanner& rp,
                         std::vector<uint8_t>& labels) {
  labels.resize(grid.spec().Cells());
  for (uint32_t c = 0; c < grid.spec().Cells(); ++c)
    labels[c] =
        static_cast<uint8_t>(*ilot::cspace::ProjectionLabel(static_cast<uint8_t>(grid.label(c))));
  if (auto st = proj.ApplyLabels(labels); !st.ok()) return st;
  proj.Publish();
  return rp.Update(proj.obstacle(), proj.human());
}

/// --drive: the robot drives from `from` to `goal` in the simulated cell as the live cell does
/// it (every fused update is projected with the product's label policy and replanned from the
/// measured joints, the trajectory goes to the simulator at once); nothing gates it. Every
/// change of the replan outcome is printed with the blockers of the robot's and the goal's
/// C-cells; one JSON line at the end.
absl::Status Drive(const Scenario& base, bool people, double settle_s,
                   const ilot::perception::GridParams& params, ilot::cspace::RunSource& src,
                   ilot::cspace::CSpaceProjection& proj, ilot::replan::Replanner& rp,
                   const std::vector<ilot::sim::DepthCameraConfig>& cams,
                   const std::vector<double>& from, const std::vector<double>& goal,
                   const std::string& goal_name, bool with_exact) {
  constexpr double kDriveS = 40.0, kTolerance = 0.02;  // the mission executor's arrival tolerance
  const auto& robot = base.robot;
  const int n = robot.planning_dofs();
  Scenario sc = base;
  sc.q_initial = from;
  sc.cycle.reset();
  if (!people) sc.people.clear();
  auto sim = ilot::scenario::CellSimulator::Create(sc);
  if (!sim.ok()) return sim.status();
  auto rig = ilot::scenario::PerceptionRig::Create(sc, params);
  if (!rig.ok()) return rig.status();
  std::vector<Eigen::Isometry3d> X_0C;
  for (const auto& c : cams) X_0C.push_back((*rig)->X_0W() * c.X_WC);
  const auto& cgrid = rp.maps().grid;
  Eigen::VectorXd qg(n);
  for (int i = 0; i < n; ++i) qg[i] = goal[static_cast<size_t>(i)];
  auto here = [&] {
    Eigen::VectorXd h(n);
    for (int i = 0; i < n; ++i) h[i] = (*sim)->joint_positions()[static_cast<size_t>(i)];
    return h;
  };
  std::map<std::string, int> outcomes;
  std::string last;
  int replans = 0;
  double reached_s = -1;
  rp.Reset();
  std::vector<uint8_t> labels_u8;
  ilot::planning::ExactChecker exact(robot);
  std::vector<double> replan_ms;  // exact checker update + replan, wall time
  const ilot::util::Clock& clock = ilot::util::RealClock::Instance();
  // A planning configuration with the other (wrist) joints where the simulated robot has them.
  auto full = [&](const Eigen::VectorXd& q) {
    std::vector<double> f = robot.FullConfig(std::vector<double>(q.data(), q.data() + n));
    for (size_t j = static_cast<size_t>(n); j < f.size(); ++j) f[j] = (*sim)->joint_positions()[j];
    return f;
  };
  while ((*sim)->now_s() < settle_s + kDriveS && reached_s < 0) {
    for (const auto& b : (*sim)->Step(1.0 / 30.0)) {
      auto up = (*rig)->Feed(b);
      if (!up.ok()) return up.status();
      if (!up->has_value() || (*sim)->now_s() < settle_s) continue;
      const auto& grid = (*rig)->grid();
      if (auto st = ProjectInto(grid, proj, rp, labels_u8); !st.ok()) return st;
      const int64_t t_exact = clock.MonotonicNs();
      const Eigen::VectorXd h = here();
      if (with_exact && rp.EndsBlocked(h, qg)) {  // as the planning service: only when needed
        if (auto st = exact.SetCells(grid.spec(), labels_u8); !st.ok()) return st;
        if (auto st = exact.SetWrist((*sim)->joint_positions()); !st.ok()) return st;
      }
      const auto r = rp.Replan(h, qg, {}, with_exact ? &exact : nullptr);
      replan_ms.push_back(clock.MsSince(t_exact));
      ++replans;
      const std::string status(ilot::planning::PlanStatusName(r.status));
      ++outcomes[status];
      if (status != last) {
        std::string ends;
        for (const auto& [what, q] : {std::pair{"robot", h}, std::pair{"goal", qg}}) {
          const auto shapes = ilot::scenario::RobotCapsules(base.RobotShapes0(full(q)));
          auto counted = CountBlockers(grid, src, cgrid.CellAtJoints(q), shapes, X_0C, cams,
                                       (*rig)->X_W0(), what);
          if (!counted.ok()) return counted.status();
          const auto& w = counted->why;
          absl::StrAppend(&ends, " ", what, " {", counted->Labels(),
                          absl::StrFormat("} unknown out/robot/static/mixed/open %d/%d/%d/%d/%d",
                                          w[0], w[1], w[2], w[3], w[4]));
        }
        std::fprintf(stderr, "%6.2f s  %s  |q-goal| %.3f rad%s\n  %s\n", (*sim)->now_s(),
                     status.c_str(), (h - qg).cwiseAbs().maxCoeff(), ends.c_str(),
                     r.reason.c_str());
        last = status;
      }
      ilot::scenario::JointTrajectory jt;
      for (const auto& wp : r.trajectory.waypoints) {
        jt.points.push_back({wp.t, full(wp.q)});
      }
      if (!jt.points.empty()) {
        if (auto st = (*sim)->SetTrajectory(std::move(jt)); !st.ok()) return st;
      }
      if ((here() - qg).cwiseAbs().maxCoeff() <= kTolerance) reached_s = (*sim)->now_s() - settle_s;
    }
  }
  std::sort(replan_ms.begin(), replan_ms.end());
  auto pct = [&](double p) {
    return replan_ms.empty()
               ? 0.0
               : replan_ms[static_cast<size_t>(p * static_cast<double>(replan_ms.size() - 1))];
  };
  std::string counts;
  for (const auto& [s, k] : outcomes)
    absl::StrAppend(&counts, counts.empty() ? "" : ",", "\"", s, "\":", k);
  std::printf(
      "{\"bench\":\"blockers\",\"scenario\":\"%s\",\"drive_to\":\"%s\",\"reached\":%s,"
      "\"reached_s\":%.2f,\"replans\":%d,\"outcomes\":{%s},\"exact\":%s,"
      "\"replan_ms_p50\":%.2f,\"replan_ms_p99\":%.2f,\"replan_ms_max\":%.2f}\n",
      base.name.c_str(), goal_name.c_str(), reached_s >= 0 ? "true" : "false", reached_s, replans,
      counts.c_str(), with_exact ? "true" : "false", pct(0.5), pct(0.99),
      replan_ms.empty() ? 0.0 : replan_ms.back());
  std::fflush(stdout);
  return absl::OkStatus();
}

int RunBlockers(const ilot::cli::Args& args) {
  ilot::util::KeepLargeBuffers();
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const bool people = ilot::cli::HasFlag(args, "--people");
  auto seconds = ilot::cli::FlagDouble(args, "--seconds", quick ? 1.0 : 2.0);
  if (seconds.ok() && !(*seconds >= 0.1 && *seconds <= 60.0))
    seconds = absl::InvalidArgumentError("--seconds: must be in [0.1, 60]");
  if (!seconds.ok()) {
    std::fprintf(stderr, "blockers bench: %s\n", seconds.status().ToString().c_str());
    return 2;
  }
  ilot::perception::GridParams params;
  auto margin = ilot::cli::FlagDouble(args, "--robot-margin", params.robot_margin_m);
  if (margin.ok() && !(*margin >= 0 && *margin <= 0.5))
    margin = absl::InvalidArgumentError("--robot-margin: must be in [0, 0.5] m");
  if (!margin.ok()) {
    std::fprintf(stderr, "blockers bench: %s\n", margin.status().ToString().c_str());
    return 2;
  }
  params.robot_margin_m = *margin;
  const std::optional<std::string> only = ilot::cli::Flag(args, "--scenario");
  constexpr std::array<const char*, 3> kScenarios = {"scara-table", "baxter-table",
                                                     "cooking-island"};
  if (only && std::find(kScenarios.begin(), kScenarios.end(), *only) == kScenarios.end()) {
    std::fprintf(stderr,
                 "blockers bench: --scenario: '%s' is none of scara-table, baxter-table, "
                 "cooking-island\n",
                 only->c_str());
    return 2;
  }
  for (const char* name : kScenarios) {
    if (only && *only != name) continue;
    auto fail = [&](const absl::Status& st) {
      std::fprintf(stderr, "blockers bench: %s: %s\n", name, st.ToString().c_str());
      return 1;
    };
    auto loaded = Scenario::Load(std::string("scenarios/") + name + ".yaml");
    if (!loaded.ok()) return fail(loaded.status());
    const Scenario& base = *loaded;
    const auto& robot = base.robot;
    auto src = bench::OpenOrBuildScenarioLut(base, "blockers bench");
    if (!src.ok()) return fail(src.status());
    auto shared_src = std::make_shared<ilot::cspace::RunSource>(*std::move(src));
    auto proj = ilot::cspace::CSpaceProjection::Create(shared_src);
    if (!proj.ok()) return fail(proj.status());
    auto delta = ilot::cli::FlagDouble(args, "--delta", 2.0);
    if (!delta.ok()) return fail(delta.status());
    auto rp = ilot::replan::Replanner::Create(robot, {.delta = *delta});
    if (!rp.ok()) return fail(rp.status());
    const auto& cgrid = rp->maps().grid;
    std::vector<std::pair<std::string, std::vector<double>>> configs = {
        {"initial", base.q_initial}};
    for (const auto& s : base.stations) configs.emplace_back(s.name, s.q);
    std::vector<ilot::sim::DepthCameraConfig> cams;
    for (const auto& s : base.sensors) {
      if (s.kind == ilot::sensors::SensorKind::kTof) cams.push_back(s.tof);
    }
    const std::optional<std::string> at = ilot::cli::Flag(args, "--at");
    const std::vector<double>* q_at = nullptr;
    for (const auto& [config, q] : configs) {
      if (at && config == *at) q_at = &q;
    }
    if (at && !q_at) return fail(absl::InvalidArgumentError("--at: no configuration " + *at));
    if (const auto goal_name = ilot::cli::Flag(args, "--drive")) {
      const std::vector<double>* q_goal = nullptr;
      for (const auto& [config, q] : configs) {
        if (config == *goal_name) q_goal = &q;
      }
      if (!q_goal)
        return fail(absl::InvalidArgumentError("--drive: no configuration " + *goal_name));
      if (auto st = Drive(base, people, *seconds, params, *shared_src, *proj, *rp, cams,
                          q_at ? *q_at : base.q_initial, *q_goal, *goal_name,
                          ilot::cli::HasFlag(args, "--exact"));
          !st.ok())
        return fail(st);
      continue;
    }
    for (const auto& [config, q] : configs) {
      Scenario sc = base;
      sc.q_initial = q_at ? *q_at : q;
      sc.cycle.reset();  // the robot stands still at q
      if (!people) sc.people.clear();
      auto sim = ilot::scenario::CellSimulator::Create(sc);
      if (!sim.ok()) return fail(sim.status());
      auto rig = ilot::scenario::PerceptionRig::Create(sc, params);
      if (!rig.ok()) return fail(rig.status());
      double fused_s = 0;
      while ((*sim)->now_s() < *seconds) {
        for (const auto& b : (*sim)->Step(1.0 / 30.0)) {
          auto up = (*rig)->Feed(b);
          if (!up.ok()) return fail(up.status());
          if (up->has_value()) fused_s = (*sim)->now_s();
        }
      }
      Eigen::VectorXd qp(robot.planning_dofs());
      for (int i = 0; i < qp.size(); ++i) qp[i] = q[static_cast<size_t>(i)];
      const int64_t target = cgrid.CellAtJoints(qp);
      if (target < 0) return fail(absl::InvalidArgumentError(config + ": outside the C-space"));
      const auto& grid = (*rig)->grid();
      // The robot's real shapes at the configuration (distances of the blockers to it).
      const auto shapes = ilot::scenario::RobotCapsules(base.RobotShapes0(q));
      if (getenv("BLOCKERS_DEBUG")) {
        // Blockers of the 2n axis neighbours of the C-cell, by label.
        const auto& topo = cgrid.topology;
        for (int ax = 0; ax < topo.Rank(); ++ax) {
          for (int dir : {-1, 1}) {
            const int64_t nb = topo.Step(target, ax, dir);
            if (nb < 0) continue;
            std::map<std::string, int> n_by;
            double dmin = 1e9;
            for (uint32_t c = 0; c < grid.spec().Cells(); ++c) {
              const CellLabel l = grid.label(c);
              if (*ilot::cspace::ProjectionLabel(static_cast<uint8_t>(l)) ==
                  ilot::cspace::Label::kFree)
                continue;
              bool hit = false;
              (void)shared_src->ForEachRun(
                  c, [&](uint32_t st, uint32_t len) { hit |= nb >= st && nb < int64_t{st} + len; });
              if (!hit) continue;
              ++n_by[ilot::perception::ToString(l)];
              if (l == CellLabel::kUnknown) {
                const Eigen::Vector3d pw = (*rig)->X_W0() * grid.spec().Center(c);
                std::fprintf(stderr, "nbcell %d %d %.2f %.2f %.2f occ %.2f know %.2f\n", ax, dir,
                             pw.x(), pw.y(), pw.z(), double{grid.occupancy(c)},
                             double{grid.knowledge(c)});
              }
              for (const auto& cap : shapes)
                dmin = std::min(
                    dmin, SegmentDistance(grid.spec().Center(c), cap.a_W, cap.b_W) - cap.radius_m);
            }
            std::fprintf(stderr, "neighbour %s axis %d %+d:", config.c_str(), ax, dir);
            for (const auto& [l, n] : n_by) std::fprintf(stderr, " %s %d", l.c_str(), n);
            std::fprintf(stderr, " min_dist %.3f\n", dmin);
          }
        }
      }
      if (getenv("BLOCKERS_DEBUG")) {
        double best = 1e9;
        Eigen::Vector3d where = Eigen::Vector3d::Zero();
        int n_h = 0;
        for (uint32_t c = 0; c < grid.spec().Cells(); ++c) {
          if (grid.label(c) != CellLabel::kHuman) continue;
          ++n_h;
          for (const auto& cap : shapes) {
            const double d =
                SegmentDistance(grid.spec().Center(c), cap.a_W, cap.b_W) - cap.radius_m;
            if (d < best) {
              best = d;
              where = (*rig)->X_W0() * grid.spec().Center(c);
            }
          }
        }
        std::fprintf(stderr, "humans %s: %d cells, nearest to the robot %.3f at %.2f %.2f %.2f\n",
                     config.c_str(), n_h, best, where.x(), where.y(), where.z());
      }
      std::vector<Eigen::Isometry3d> X_0C;
      for (const auto& c : cams) X_0C.push_back((*rig)->X_0W() * c.X_WC);
      if (getenv("BLOCKERS_DEBUG")) {
        for (const auto& cap : shapes) {
          const Eigen::Vector3d a = (*rig)->X_W0() * cap.a_W, b = (*rig)->X_W0() * cap.b_W;
          std::fprintf(stderr, "shape %s %.2f %.2f %.2f -> %.2f %.2f %.2f r %.2f\n", config.c_str(),
                       a.x(), a.y(), a.z(), b.x(), b.y(), b.z(), cap.radius_m);
        }
      }
      auto counted =
          CountBlockers(grid, *shared_src, target, shapes, X_0C, cams, (*rig)->X_W0(), config);
      if (!counted.ok()) return fail(counted.status());
      const auto& [by_label, min_dist, why] = *counted;
      // Plannable from where the robot stands (--at) in the perceived C-space?
      std::string plan = "null";
      if (q_at) {
        std::vector<uint8_t> labels_u8;
        if (auto st = ProjectInto(grid, *proj, *rp, labels_u8); !st.ok()) return fail(st);
        rp->Reset();
        Eigen::VectorXd from(robot.planning_dofs());
        for (int i = 0; i < from.size(); ++i) from[i] = (*q_at)[static_cast<size_t>(i)];
        const auto r = rp->Replan(from, qp);
        plan = absl::StrCat("\"", std::string(ilot::planning::PlanStatusName(r.status)), "\"");
        if (getenv("BLOCKERS_DEBUG"))
          std::fprintf(stderr, "plan %s: %s (%zu waypoints)\n", config.c_str(), r.reason.c_str(),
                       r.trajectory.waypoints.size());
      }
      std::string labels, dists;
      for (const auto& [l, n] : by_label)
        absl::StrAppend(&labels, labels.empty() ? "" : ",", "\"", l, "\":", n);
      for (const auto& [l, d] : min_dist)
        absl::StrAppend(&dists, dists.empty() ? "" : ",", "\"", l,
                        "\":", absl::StrFormat("%.3f", d));
      std::printf(
          "{\"bench\":\"blockers\",\"scenario\":\"%s\",\"config\":\"%s\",\"free\":%s,"
          "\"blockers\":{%s},\"unknown\":{\"out_of_view\":%d,\"shadow_robot\":%d,"
          "\"shadow_static\":%d,\"shadow_mixed\":%d,\"open\":%d},\"min_dist_m\":{%s},"
          "\"plan\":%s,\"fused_s\":%.2f}\n",
          name, config.c_str(), by_label.empty() ? "true" : "false", labels.c_str(), why[0], why[1],
          why[2], why[3], why[4], dists.c_str(), plan.c_str(), fused_s);
      std::fflush(stdout);
    }
  }
  return 0;
}

const ilot::cli::Registrar kReg{
    "blockers", "perceived cells that make each scenario configuration a C-obstacle, and why",
    &RunBlockers};

}  // namespace
