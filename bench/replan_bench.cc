// `ilot-bench replan [--quick] [--frames N] [--per-frame]`: the dynamic chain of the thesis
// (THESIS-DIGEST.md §3 end, §4-§6) at 30 Hz input. Baxter right arm, scenes/baxter-table.yaml,
// the operator's capsules moving at 0.5 m/s (seeded random walk, the arm reaching in and out).
// Per frame, timed: C-space update from the changed workspace cells (cspace::CSpaceProjection
// ApplyLabels + Publish, incremental), distance maps (D, D_human, fusion; one thread), replan
// (SkeletonAStar with its incrementally invalidated skeleton memo) from the robot's current
// configuration, dynamic trajectory fusion. The human voxelisation (the simulator standing in for
// perception) is reported apart. LUT: --quick builds a 5 cm grid LUT once (cached in out/luts/),
// else the reference 2.5 cm LUT (out/luts/baxter-right.lut, ~1 min to build the first time).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "ilot/cspace/cspace_projection.h"
#include "ilot/lut/lut_file.h"
#include "ilot/lut/lut_request.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/replan/replanner.h"
#include "ilot/scene/pipeline.h"
#include "ilot/trajectory/trajectory.h"
#include "ilot/util/cli.h"

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
constexpr double kDeg = std::numbers::pi / 180.0;

double Pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())) - 1));
  return v[i];
}

/// Seeded random walk of the operator: x-y offset moving at `speed` towards random targets.
class Walk {
 public:
  Walk(uint32_t seed, double speed) : rng_(seed), speed_(speed) { Pick(); }
  Eigen::Vector2d Step(double dt) {
    Eigen::Vector2d d = target_ - p_;
    const double step = speed_ * dt;
    if (d.norm() <= step) {
      p_ = target_;
      Pick();
    } else {
      p_ += d.normalized() * step;
    }
    return p_;
  }

 private:
  void Pick() {
    std::uniform_real_distribution<double> x(-0.20, 0.05), y(-0.45, 0.35);
    target_ = {x(rng_), y(rng_)};
  }
  std::mt19937 rng_;
  double speed_;
  Eigen::Vector2d p_ = Eigen::Vector2d::Zero(), target_ = Eigen::Vector2d::Zero();
};

int RunReplanBench(const ilot::cli::Args& args) {
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const bool per_frame = ilot::cli::HasFlag(args, "--per-frame");
  const absl::StatusOr<int> frames_flag = ilot::cli::FlagInt(args, "--frames", quick ? 90 : 300, 2);
  if (!frames_flag.ok()) return ilot::cli::UsageError("replan bench", frames_flag.status());
  const int frames = *frames_flag;
  auto robot = ilot::robot::RobotModel::Load("robots/baxter-right.yaml");
  auto scene = ilot::scene::Scene::Load("scenes/baxter-table.yaml");
  if (!robot.ok() || !scene.ok()) {
    std::fprintf(stderr, "replan bench: %s / %s\n", robot.status().ToString().c_str(),
                 scene.status().ToString().c_str());
    return 1;
  }
  const ilot::grid::WorkspaceGrid grid =
      quick ? ilot::grid::WorkspaceGrid{{-1.025, -1.025, -0.675}, 0.05, {41, 41, 31}}
            : *robot->reference_grid();
  const std::string lut_path =
      quick ? "out/luts/baxter-right-5cm.lut" : "out/luts/baxter-right.lut";
  const auto hash = ilot::lut::ContentHash(*robot, grid, {});
  double build_s = 0;
  auto src = ilot::cspace::RunSource::Open(lut_path, hash);
  if (!src.ok()) {
    std::fprintf(stderr, "replan bench: building %s (%s)\n", lut_path.c_str(),
                 ilot::grid::FormatGrid(grid).c_str());
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(lut_path).parent_path(), ec);
    ilot::lut::BuildOptions o;
    o.grid = grid;
    o.threads = 2;
    auto st = ilot::lut::BuildLut(*robot, o, lut_path);
    if (!st.ok()) {
      std::fprintf(stderr, "replan bench: %s\n", st.status().ToString().c_str());
      return 1;
    }
    build_s = st->seconds;
    src = ilot::cspace::RunSource::Open(lut_path, hash);
    if (!src.ok()) {
      std::fprintf(stderr, "replan bench: %s\n", src.status().ToString().c_str());
      return 1;
    }
  }
  auto projection = ilot::cspace::CSpaceProjection::Create(
      std::make_shared<ilot::cspace::RunSource>(*std::move(src)));
  auto maps = ilot::maps::EmptyMaps(*robot);
  if (!projection.ok() || !maps.ok()) {
    std::fprintf(stderr, "replan bench: setup failed\n");
    return 1;
  }
  ilot::scene::Scene statics, humans;
  for (const auto& o : scene->objects) (o.human ? humans : statics).objects.push_back(o);
  const std::vector<uint8_t> static_labels = ilot::scene::Voxelize(statics, grid);
  const float k_h = 1.5f;
  const double delta = 2.0;
  const auto period = ilot::maps::Periods(*robot);

  Walk walk(2024, 0.5);
  const double dt = 1.0 / 30.0;
  auto humans_at = [&](const Eigen::Vector2d& off, double t) {
    ilot::scene::Scene h = humans;
    for (auto& o : h.objects) {
      const Eigen::Vector3d d(off.x(), off.y(), 0);
      o.shape.a += d;
      o.shape.b += d;
      if (o.name == "arm")
        o.shape.b.x() -= 0.15 * (1 + std::sin(2 * std::numbers::pi * 0.3 * t));  // reach in/out
    }
    return h;
  };
  std::vector<uint8_t> labels = static_labels;
  auto compose = [&](const ilot::scene::Scene& h) {
    labels = static_labels;
    const auto hl = ilot::scene::Voxelize(h, grid);
    for (size_t c = 0; c < labels.size(); ++c) {
      if (hl[c]) labels[c] = hl[c];
    }
  };
  // Frame 0: full rebuild, then pick clear start / goal cells near the nominal configurations.
  compose(humans_at(Eigen::Vector2d::Zero(), 0));
  if (!projection->ApplyLabels(labels).ok()) return 1;
  projection->Publish();
  if (!ilot::maps::UpdateMaps(projection->obstacle(), projection->human(), k_h, *maps).ok())
    return 1;
  auto& g = maps->grid;
  const int64_t a_cell = ilot::maps::NearestClearCell(
      g, g.CellAtJoints(Eigen::Vector4d(-40, -30, 0, 70) * kDeg), delta + 1);
  const int64_t b_cell = ilot::maps::NearestClearCell(
      g, g.CellAtJoints(Eigen::Vector4d(40, -30, 0, 70) * kDeg), delta + 1);
  if (a_cell < 0 || b_cell < 0) {
    std::fprintf(stderr, "replan bench: no clear start/goal cell\n");
    return 1;
  }
  // The online chain under test: replan::Replanner (maps on 2 threads, skeleton A* with its
  // memo kept across frames, fusion with the current path, speed-modulated timing).
  auto replanner =
      ilot::replan::Replanner::Create(*robot, {.delta = delta, .k_h = k_h, .threads = 2});
  if (!replanner.ok()) {
    std::fprintf(stderr, "replan bench: %s\n", replanner.status().ToString().c_str());
    return 1;
  }
  Eigen::VectorXd here_q = g.JointsOfCell(a_cell);
  int64_t goal = b_cell;
  std::vector<double> total, update, maps_ms, plan, fuse, vox, changed_w, changed_c;
  int ok = 0, legs = 0;
  for (int f = 1; f <= frames; ++f) {
    const double t = f * dt;
    const auto t0 = Clock::now();
    compose(humans_at(walk.Step(dt), t));
    const auto t1 = Clock::now();
    if (!projection->ApplyLabels(labels).ok()) return 1;
    const auto changed = projection->Publish();
    const auto t2 = Clock::now();
    if (!replanner->Update(projection->obstacle(), projection->human()).ok()) return 1;
    const auto t3 = Clock::now();
    const auto r = replanner->Replan(here_q, g.JointsOfCell(goal));
    const auto t4 = Clock::now();
    const bool planned = r.status == ilot::planning::PlanStatus::kSuccess;
    ok += planned ? 1 : 0;
    vox.push_back(Ms(t0, t1));
    update.push_back(Ms(t1, t2));
    maps_ms.push_back(Ms(t2, t3));
    plan.push_back(r.plan_ms);
    fuse.push_back(Ms(t3, t4) - r.plan_ms);  // fusion + densify + time parametrisation
    total.push_back(Ms(t1, t4));
    changed_w.push_back(static_cast<double>(projection->last_stats().cells_changed));
    changed_c.push_back(static_cast<double>(changed.size()));
    if (per_frame) {
      std::printf(
          "{\"bench\":\"replan\",\"frame\":%d,\"ms\":%.3f,\"update_ms\":%.3f,\"maps_ms\":%.3f,"
          "\"plan_ms\":%.3f,"
          "\"fuse_ms\":%.3f,\"changed_wcells\":%lld,\"changed_ccells\":%zu,\"status\":\"%s\","
          "\"fused\":%s}\n",
          f, total.back(), update.back(), maps_ms.back(), plan.back(), fuse.back(),
          static_cast<long long>(projection->last_stats().cells_changed), changed.size(),
          std::string(ilot::planning::PlanStatusName(r.status)).c_str(),
          r.fused ? "true" : "false");
    }
    // The robot moves one path point every other frame; at the goal it turns back.
    if (planned && f % 2 == 0 && r.path.size() > 1) here_q = r.path[1];
    if (g.CellAtJoints(here_q) == goal) {
      goal = goal == b_cell ? a_cell : b_cell;
      replanner->Reset();
      ++legs;
    }
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  std::printf(
      "{\"bench\":\"replan\",\"robot\":\"baxter-right\",\"scene\":\"%s\",\"grid\":\"%s\","
      "\"wcells\":%lld,"
      "\"ccells\":%lld,\"frames\":%d,\"input_hz\":30,\"p50_ms\":%.3f,\"p99_ms\":%.3f,\"max_ms\":%."
      "3f,"
      "\"target_p99_ms\":20,\"update_p50_ms\":%.3f,\"update_p99_ms\":%.3f,\"maps_p50_ms\":%.3f,"
      "\"maps_p99_ms\":%.3f,\"plan_p50_ms\":%.3f,\"plan_p99_ms\":%.3f,\"fuse_p50_ms\":%.3f,"
      "\"voxelize_p50_ms\":%.3f,\"mean_changed_wcells\":%.1f,\"mean_changed_ccells\":%.1f,"
      "\"replans_ok\":%d,\"legs_done\":%d,\"threads\":2,\"lut_build_s\":%.1f}\n",
      scene->name.c_str(), ilot::grid::FormatGrid(grid).c_str(),
      static_cast<long long>(grid.Cells()), static_cast<long long>(g.topology.Cells()), frames,
      Pct(total, 0.5), Pct(total, 0.99), Pct(total, 1.0), Pct(update, 0.5), Pct(update, 0.99),
      Pct(maps_ms, 0.5), Pct(maps_ms, 0.99), Pct(plan, 0.5), Pct(plan, 0.99), Pct(fuse, 0.5),
      Pct(vox, 0.5), mean(changed_w), mean(changed_c), ok, legs, build_s);
  return 0;
}

const ilot::cli::Registrar kReg{
    "replan", "Baxter with a moving human at 30 Hz: C-space update + maps + replan + fusion",
    &RunReplanBench};

}  // namespace
