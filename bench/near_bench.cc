// `ilot-bench near [--quick] [--scenes N] [--pairs K] [--lut PATH]`: planning next to surfaces
// (issue 14). Per robot (Baxter right arm with its reference LUT, or the on-demand projector
// without one; the SCARA IRB 910SC), N seeded random table scenes; in each, K start/goal pairs
// sampled with an exact clearance of 1-5 cm (robot's real bodies vs the scene's shapes and its
// occupied cells as boxes). Each pair is planned by the plain skeleton planner (the baseline: it
// refuses C-obstacle cells) and by planning::PlanNear (connections checked exactly). Every found
// path is densified (<= 0.25 deg per joint step, the short way round on periodic axes) and
// checked again, independently, with
// scene::WorkspaceClearance against the same geometry.
// One JSON line per pair, one summary line per robot:
//   refused_clear_share   pairs refused with START/GOAL_IN_COLLISION although the refused end is
//                         clear by >= 2 cm (target 0); baseline_refused_clear_share: the plain
//                         planner's share
//   collisions            found paths whose independent check touches an obstacle (target 0)
//   found_share, min_clearance_m (over found paths), plan_ms_p50 / p99 (PlanNear, exact checks
//   included).
// Exit status 1 when a found path touches an obstacle (the quick run is a CTest smoke test).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/planning/near.h"
#include "ilot/scene/pipeline.h"
#include "ilot/scene/workspace_clearance.h"
#include "ilot/util/cli.h"

namespace {

using ilot::planning::NearPlan;
using ilot::planning::PlanStatus;
constexpr double kDeg = std::numbers::pi / 180.0;

struct RobotCase {
  std::string name, file;
  ilot::scene::ClutterOptions clutter;
  std::vector<ilot::robot::Shape> fixed;  ///< static shapes added to every scene
};

/// Occupied cells as boxes, merged along x: the bench's own twin of ExactChecker::SetCells.
std::vector<ilot::scene::SceneObject> CellBoxes(const ilot::grid::WorkspaceGrid& g,
                                                const std::vector<uint8_t>& labels) {
  std::vector<ilot::scene::SceneObject> out;
  for (int k = 0; k < g.dims[2]; ++k) {
    for (int j = 0; j < g.dims[1]; ++j) {
      int i = 0;
      while (i < g.dims[0]) {
        const auto occ = [&](int x) {
          const uint8_t l = labels[static_cast<size_t>(g.Flat(x, j, k))];
          return l == 1 || l == 2;
        };
        if (!occ(i)) {
          ++i;
          continue;
        }
        int e = i;
        while (e < g.dims[0] && occ(e)) ++e;
        const Eigen::Vector3d lo = g.origin_0 + g.cell_m * Eigen::Vector3d(i, j, k);
        const Eigen::Vector3d hi = g.origin_0 + g.cell_m * Eigen::Vector3d(e, j + 1, k + 1);
        out.push_back({.name = "cells",
                       .shape = ilot::robot::Shape::Box(0.5 * (lo + hi), 0.5 * (hi - lo)),
                       .human = false});
        i = e;
      }
    }
  }
  return out;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

int RunRobot(const RobotCase& rc, const std::string& lut, int scenes, int pairs, bool per_pair) {
  auto robot = ilot::robot::RobotModel::Load(rc.file);
  if (!robot.ok()) {
    std::fprintf(stderr, "near bench: %s\n", robot.status().ToString().c_str());
    return 1;
  }
  std::string lut_used = lut;
  auto p = ilot::scene::OfflinePipeline::Create(*robot, std::nullopt, lut);
  if (!p.ok() && !lut.empty()) {
    std::fprintf(stderr, "near bench: %s: %s; projecting on demand\n", lut.c_str(),
                 p.status().ToString().c_str());
    lut_used.clear();
    p = ilot::scene::OfflinePipeline::Create(*robot, std::nullopt, "");
  }
  if (!p.ok()) {
    std::fprintf(stderr, "near bench: %s\n", p.status().ToString().c_str());
    return 1;
  }
  const ilot::planning::NearOptions opt;
  ilot::planning::SkeletonAStar planner({.skeleton = {.delta = 2.0}});
  std::mt19937 rng(20261221);
  int total = 0, found = 0, refused_clear = 0, baseline_refused_clear = 0, collisions = 0,
      connected = 0, no_pair = 0;
  double min_clear = std::numeric_limits<double>::infinity();
  std::vector<double> plan_ms;
  for (int s = 0; s < scenes; ++s) {
    const uint32_t seed = static_cast<uint32_t>(5000 + s);
    ilot::scene::Scene scene = ilot::scene::RandomClutter(seed, rc.clutter);
    for (const auto& f : rc.fixed) scene.objects.push_back({.name = "fixed", .shape = f});
    if (auto st = p->SetScene(scene, 1.5); !st.ok()) {
      std::fprintf(stderr, "near bench: %s\n", st.ToString().c_str());
      return 1;
    }
    std::vector<ilot::robot::Shape> statics;
    for (const auto& o : scene.objects) statics.push_back(o.shape);
    ilot::planning::ExactChecker exact(*robot);
    if (auto st = exact.SetCells(p->grid(), p->labels()); !st.ok()) {
      std::fprintf(stderr, "near bench: %s\n", st.ToString().c_str());
      return 1;
    }
    exact.SetStatic(statics);
    ilot::scene::Scene check_scene = scene;  // independent check: shapes + cell boxes
    for (auto& o : CellBoxes(p->grid(), p->labels())) check_scene.objects.push_back(o);
    const ilot::scene::WorkspaceClearance ref(*robot, check_scene);
    const auto& g = p->maps().grid;
    auto sample = [&](Eigen::VectorXd* q, double* c) {
      for (int tries = 0; tries < 20000; ++tries) {
        Eigen::VectorXd x(robot->planning_dofs());
        for (int a = 0; a < x.size(); ++a) {
          const auto& ax = robot->axes()[static_cast<size_t>(a)];
          x[a] = std::uniform_real_distribution<double>(ax.limit_min, ax.limit_max)(rng);
        }
        const double d = exact.Clearance(x);
        if (d >= 0.01 && d <= 0.05) {
          *q = x;
          *c = d;
          return true;
        }
      }
      return false;
    };
    for (int k = 0; k < pairs; ++k) {
      Eigen::VectorXd qs, qg;
      double cs = 0, cg = 0;
      if (!sample(&qs, &cs) || !sample(&qg, &cg)) {
        ++no_pair;
        continue;
      }
      ++total;
      // Baseline: the plain skeleton planner on the cells of the exact configurations.
      const auto base = planner.Plan(g, {.start = g.CellAtJoints(qs), .goal = g.CellAtJoints(qg)});
      const bool base_refused = (base.status == PlanStatus::kStartInCollision && cs >= 0.02) ||
                                (base.status == PlanStatus::kGoalInCollision && cg >= 0.02);
      baseline_refused_clear += base_refused ? 1 : 0;
      const NearPlan r = ilot::planning::PlanNear(planner, g, exact, qs, qg, opt);
      plan_ms.push_back(r.plan_time_s * 1e3);
      const bool refused = (r.status == PlanStatus::kStartInCollision && cs >= 0.02) ||
                           (r.status == PlanStatus::kGoalInCollision && cg >= 0.02);
      refused_clear += refused ? 1 : 0;
      double path_min = -1;
      bool hit = false;
      if (r.status == PlanStatus::kSuccess) {
        ++found;
        connected += (r.start_connected || r.goal_connected) ? 1 : 0;
        // Independent check of the densified path (<= 0.25 deg per joint per step).
        const auto joints = r.Joints();
        path_min = std::numeric_limits<double>::infinity();
        for (size_t i = 0; i + 1 < joints.size(); ++i) {
          // The short way round on periodic axes, as the path is driven.
          Eigen::VectorXd d = joints[i + 1] - joints[i];
          for (int a = 0; a < d.size(); ++a) {
            if (!g.topology.Periodic(a)) continue;
            const double period = g.topology.Dim(a) * g.resolution[static_cast<size_t>(a)];
            d[a] -= period * std::round(d[a] / period);
          }
          const int n =
              std::max(1, static_cast<int>(std::ceil(d.cwiseAbs().maxCoeff() / (0.25 * kDeg))));
          for (int t = (i == 0 ? 0 : 1); t <= n; ++t)
            path_min = std::min(path_min, ref.MinDistance(joints[i] + d * (double(t) / n)));
        }
        hit = path_min <= 0.0;
        collisions += hit ? 1 : 0;
        min_clear = std::min(min_clear, path_min);
      }
      if (per_pair) {
        std::string segs;
        for (const auto& sg : r.segments) {
          absl::StrAppendFormat(
              &segs, "%s{\"kind\":\"%s\",\"points\":%zu,\"min_clearance_m\":%s}",
              segs.empty() ? "" : ",", ilot::planning::SegmentKindName(sg.kind), sg.joints.size(),
              std::isinf(sg.min_clearance_m) ? "null"
                                             : absl::StrFormat("%.4f", sg.min_clearance_m));
        }
        absl::PrintF(
            "{\"bench\":\"near\",\"robot\":\"%s\",\"scene_seed\":%u,\"pair\":%d,"
            "\"start_clearance_m\":%.4f,\"goal_clearance_m\":%.4f,\"baseline\":\"%s\","
            "\"status\":\"%s\",\"refused_clear\":%s,\"collision\":%s,\"path_min_clearance_m\":%.4f,"
            "\"candidates_tried\":%d,\"plan_ms\":%.2f,\"segments\":[%s]}\n",
            rc.name, seed, k, cs, cg, ilot::planning::PlanStatusName(base.status),
            ilot::planning::PlanStatusName(r.status), refused ? "true" : "false",
            hit ? "true" : "false", path_min, r.candidates_tried, r.plan_time_s * 1e3, segs);
        std::fflush(stdout);
      }
    }
  }
  const double n = std::max(1, total);
  absl::PrintF(
      "{\"bench\":\"near\",\"summary\":true,\"robot\":\"%s\",\"lut\":\"%s\",\"scenes\":%d,"
      "\"pairs\":%d,\"unsampled_pairs\":%d,\"refused_clear_share\":%.4f,"
      "\"baseline_refused_clear_share\":%.4f,\"collisions\":%d,\"found_share\":%.4f,"
      "\"connected_share\":%.4f,\"min_clearance_m\":%.4f,\"plan_ms_p50\":%.2f,"
      "\"plan_ms_p99\":%.2f,\"margin_m\":%.3f,\"connect_margin_m\":%.3f}\n",
      rc.name, lut_used.empty() ? "projector" : lut_used, scenes, total, no_pair, refused_clear / n,
      baseline_refused_clear / n, collisions, found / n, connected / n,
      std::isinf(min_clear) ? 0.0 : min_clear, Percentile(plan_ms, 0.5), Percentile(plan_ms, 0.99),
      opt.margin_m, opt.connect_margin_m);
  std::fflush(stdout);
  if (collisions > 0) {  // a path through an obstacle is a bug, not a figure
    std::fprintf(stderr, "near bench: %s: %d found paths touch an obstacle\n", rc.name.c_str(),
                 collisions);
    return 1;
  }
  return 0;
}

int RunNearBench(const ilot::cli::Args& args) {
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const auto scenes = ilot::cli::FlagInt(args, "--scenes", quick ? 6 : 50, 1, 1000);
  if (!scenes.ok()) return ilot::cli::UsageError("near bench", scenes.status());
  const auto pairs = ilot::cli::FlagInt(args, "--pairs", quick ? 1 : 2, 1, 100);
  if (!pairs.ok()) return ilot::cli::UsageError("near bench", pairs.status());
  std::string lut = ilot::cli::FlagOr(args, "--lut", "out/luts/baxter-right.lut");
  if (!std::filesystem::exists(lut)) {
    std::fprintf(stderr, "near bench: no LUT at %s: Baxter C-cells projected on demand\n",
                 lut.c_str());
    lut.clear();
  }
  RobotCase baxter;
  baxter.name = "baxter-right";
  baxter.file = "robots/baxter-right.yaml";
  baxter.fixed = {ilot::robot::Shape::Box({0.70, -0.15, -0.44}, {0.30, 0.50, 0.02})};
  baxter.clutter.objects = 6;
  baxter.clutter.table_z = -0.42;
  baxter.clutter.r_min = 0.45;
  baxter.clutter.r_max = 0.95;
  baxter.clutter.top_min = -0.36;
  baxter.clutter.top_max = -0.20;
  baxter.clutter.tall_share = 0.0;
  RobotCase scara;
  scara.name = "abb-irb910sc-2d";
  scara.file = "robots/abb-irb910sc-2d.yaml";
  scara.fixed = {ilot::robot::Shape::Sphere({0.45, 0.05, 0.05}, 0.04)};
  scara.clutter.objects = 10;
  scara.clutter.tall_share = 0.0;
  if (int rc = RunRobot(baxter, lut, *scenes, *pairs, !quick); rc != 0) return rc;
  return RunRobot(scara, "", *scenes, *pairs, !quick);
}

const ilot::cli::Registrar kReg{
    "near", "issue 14: starts/goals 1-5 cm from obstacles, exact connections (Baxter, SCARA)",
    &RunNearBench};

}  // namespace
