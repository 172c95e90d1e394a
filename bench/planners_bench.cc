// `ilot-bench planners [--quick] [--envs 12] [--out out/bench/planners.png] [--env-png DIR]`: the
// thesis's Figure 60 experiment (THESIS-DIGEST.md §7). SCARA IRB 910SC, planar C-space, 12 seeded
// random table environments, round trips between two fixed configurations, skeleton planner vs A*
// on obstacles inflated by delta vs RRTConnect + simplification, all smoothed, time-parametrised
// and speed-modulated the same way (scene::PlanOptions). One JSON line per (env, planner,
// direction), a summary table on stderr, a bar plot PNG; then a Baxter 4-D line: plan + on-demand
// skeleton on scenes/baxter-table.yaml (target <= 10 ms).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/scene/pipeline.h"
#include "ilot/scene/render.h"
#include "ilot/util/cli.h"

namespace {

using ilot::scene::OfflinePipeline;
using ilot::scene::PlanReport;
constexpr double kDeg = std::numbers::pi / 180.0;
const char* const kPlanners[] = {"skeleton", "astar-inflated", "rrtconnect"};

struct Row {
  int env = 0;
  uint32_t seed = 0;
  std::string planner, direction;
  PlanReport r;
};

/// x-y of the tool (frame 2 origin) at planning configuration q.
Eigen::Vector2d ToolXY(const ilot::robot::RobotModel& robot, const Eigen::VectorXd& q) {
  const std::vector<double> qp(q.data(), q.data() + q.size());
  const auto frames = robot.Forward(robot.FullConfig(qp));
  return (robot.X_W0().inverse() * frames[2].translation()).head<2>();
}

void Plot(const std::vector<Row>& rows, int envs, const std::string& path) {
  // Two panels: mean round-trip travel time, mean cumulative C-space clearance; bars per env.
  const int w = std::max(520, 80 + envs * 60), ph = 220, h = 2 * ph + 90;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar colours[] = {{200, 90, 20}, {40, 40, 200}, {40, 160, 40}};
  auto value = [&](int env, int p, bool time) {
    double sum = 0;
    int n = 0;
    for (const Row& r : rows) {
      if (r.env == env && r.planner == kPlanners[p] && r.r.found) {
        sum += time ? r.r.travel_time_s : r.r.cum_clearance_cspace;
        ++n;
      }
    }
    return n ? sum / n : -1.0;
  };
  for (int panel = 0; panel < 2; ++panel) {
    const bool time = panel == 0;
    double vmax = 1e-9;
    for (int e = 0; e < envs; ++e) {
      for (int p = 0; p < 3; ++p) vmax = std::max(vmax, value(e, p, time));
    }
    const int top = 30 + panel * (ph + 30), base = top + ph - 20;
    cv::putText(img, time ? "travel time per leg [s]" : "cumulative C-space clearance [cells]",
                cv::Point(10, top - 8), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    cv::line(img, cv::Point(60, base), cv::Point(w - 10, base), cv::Scalar(0, 0, 0));
    cv::putText(img, absl::StrFormat("%.3g", vmax), cv::Point(5, top + 12),
                cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (int e = 0; e < envs; ++e) {
      const int x0 = 70 + e * 60;
      for (int p = 0; p < 3; ++p) {
        const double v = value(e, p, time);
        if (v < 0) {
          cv::putText(img, "x", cv::Point(x0 + p * 16 + 3, base - 3), cv::FONT_HERSHEY_SIMPLEX,
                      0.35, colours[p]);
          continue;
        }
        const int bh = static_cast<int>((ph - 40) * v / vmax);
        cv::rectangle(img, cv::Rect(x0 + p * 16, base - bh, 14, bh), colours[p], cv::FILLED);
      }
      cv::putText(img, std::to_string(e), cv::Point(x0 + 18, base + 14), cv::FONT_HERSHEY_SIMPLEX,
                  0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
  }
  for (int p = 0; p < 3; ++p) {
    cv::rectangle(img, cv::Rect(70 + p * 150, h - 22, 12, 12), colours[p], cv::FILLED);
    cv::putText(img, kPlanners[p], cv::Point(86 + p * 150, h - 12), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  if (!cv::imwrite(path, img))
    std::fprintf(stderr, "planners bench: cannot write %s\n", path.c_str());
}

std::string Json(const Row& row) {
  const PlanReport& r = row.r;
  return absl::StrFormat(
      "{\"bench\":\"planners\",\"robot\":\"abb-irb910sc-2d\",\"env\":%d,\"seed\":%u,\"planner\":\"%"
      "s\",\"direction\":\"%s\","
      "\"found\":%s,\"reason\":\"%s\",\"travel_time_s\":%.4f,\"cum_clearance_cspace\":%.4f,"
      "\"cum_clearance_ws_m\":%.5f,\"min_clearance_cells\":%.4f,\"min_clearance_ws_m\":%.5f,"
      "\"length_rad\":%.4f,\"plan_ms\":%.3f}",
      row.env, row.seed, row.planner, row.direction, r.found ? "true" : "false",
      r.found ? "SUCCESS" : r.reason.substr(0, 40), r.travel_time_s, r.cum_clearance_cspace,
      r.cum_clearance_ws_m, r.min_clearance_cells, r.min_clearance_ws_m, r.length_rad, r.plan_ms);
}

/// Baxter 4-D: plan + on-demand skeleton on the reference scene, fresh planner each run.
int BaxterLine(bool quick) {
  auto robot = ilot::robot::RobotModel::Load("robots/baxter-right.yaml");
  auto scene = ilot::scene::Scene::Load("scenes/baxter-table.yaml");
  if (!robot.ok() || !scene.ok()) {
    std::fprintf(stderr, "planners bench: %s %s\n", robot.status().ToString().c_str(),
                 scene.status().ToString().c_str());
    return 1;
  }
  std::string lut;
  const std::string cached = "out/luts/baxter-right.lut";
  if (std::filesystem::exists(cached)) lut = cached;
  const auto t0 = std::chrono::steady_clock::now();
  auto p = OfflinePipeline::Create(*robot, std::nullopt, lut);
  if (!p.ok()) {  // a stale cache: project on demand instead
    lut.clear();
    p = OfflinePipeline::Create(*robot, std::nullopt, "");
  }
  if (!p.ok() || !p->SetScene(*scene, 1.5).ok()) {
    std::fprintf(stderr, "planners bench: baxter pipeline failed\n");
    return 1;
  }
  const double setup_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& g = p->maps().grid;
  const Eigen::VectorXd start = Eigen::Vector4d(-40, -30, 0, 70) * kDeg,
                        goal = Eigen::Vector4d(40, -30, 0, 70) * kDeg;
  // The nominal configurations, moved to the nearest cell with clearance > delta + 1 if needed.
  const int64_t s_cell = ilot::maps::NearestClearCell(g, g.CellAtJoints(start), 3.0);
  const int64_t g_cell = ilot::maps::NearestClearCell(g, g.CellAtJoints(goal), 3.0);
  // Wall time and this thread's CPU time (the figure that other load on the machine disturbs
  // least) of each cold plan.
  auto thread_cpu_ms = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
  };
  auto minor_faults = [] {
    rusage u{};
    getrusage(RUSAGE_THREAD, &u);
    return static_cast<long long>(u.ru_minflt);
  };
  long long faults = 0;
  std::vector<double> ms, cpu_ms;
  ilot::planning::PlanResult last;
  for (int it = 0; it < (quick ? 5 : 30); ++it) {
    ilot::planning::SkeletonAStar dut({.skeleton = {.delta = 2.0}});
    const auto t = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    const long long f0 = minor_faults();
    last = dut.Plan(g, {.start = s_cell, .goal = g_cell});
    cpu_ms.push_back(thread_cpu_ms() - c0);
    faults += minor_faults() - f0;
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count());
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu_ms.begin(), cpu_ms.end());
  std::printf(
      "{\"bench\":\"planners\",\"robot\":\"baxter-right\",\"case\":\"plan+skeleton\",\"scene\":\"%"
      "s\","
      "\"ccells\":%lld,\"found\":%s,\"reason\":\"%s\",\"path_cells\":%zu,\"skeleton_evaluations\":%"
      "lld,"
      "\"expanded\":%lld,\"ms_p50\":%.3f,\"ms_min\":%.3f,\"ms_max\":%.3f,\"cpu_ms_p50\":%.3f,"
      "\"page_faults_per_plan\":%lld,"
      "\"target_ms\":10,\"lut\":"
      "\"%s\","
      "\"setup_s\":%.2f,\"project_ms\":%.1f,\"maps_ms\":%.2f}\n",
      p->scene().name.c_str(), static_cast<long long>(g.topology.Cells()),
      last.status == ilot::planning::PlanStatus::kSuccess ? "true" : "false",
      std::string(ilot::planning::PlanStatusName(last.status)).c_str(), last.cells.size(),
      static_cast<long long>(last.skeleton_evaluations), static_cast<long long>(last.expanded),
      ms[ms.size() / 2], ms.front(), ms.back(), cpu_ms[cpu_ms.size() / 2],
      faults / static_cast<long long>(ms.size()), lut.empty() ? "projector" : "file", setup_s,
      p->timing().project_ms, p->timing().maps_ms);
  std::fflush(stdout);
  return 0;
}

int RunPlannersBench(const ilot::cli::Args& args) {
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const std::string png = ilot::cli::FlagOr(
      args, "--out", quick ? "out/bench/planners-quick.png" : "out/bench/planners.png");
  const absl::StatusOr<int> envs_flag = ilot::cli::FlagInt(args, "--envs", quick ? 4 : 12, 1, 99);
  if (!envs_flag.ok()) return ilot::cli::UsageError("planners bench", envs_flag.status());
  const int envs = *envs_flag;
  // --env-png DIR: one C-space picture per (env, planner), a_to_b: obstacles, skeleton, path.
  const std::string env_png = ilot::cli::FlagOr(args, "--env-png", "");
  auto robot = ilot::robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  if (!robot.ok()) {
    std::fprintf(stderr, "planners bench: %s\n", robot.status().ToString().c_str());
    return 1;
  }
  const Eigen::VectorXd qa = Eigen::Vector2d(-110, 70) * kDeg,
                        qb = Eigen::Vector2d(110, -70) * kDeg;
  ilot::scene::ClutterOptions clutter;
  clutter.objects = 10;
  clutter.tall_share = 0.0;  // a tall post hit by link 1 walls off a whole q1 band: often no path
  clutter.keep_clear = {ToolXY(*robot, qa), ToolXY(*robot, qb)};
  clutter.keep_clear_m = 0.08;
  auto p = OfflinePipeline::Create(*robot, std::nullopt, "");
  if (!p.ok()) {
    std::fprintf(stderr, "planners bench: %s\n", p.status().ToString().c_str());
    return 1;
  }
  std::vector<Row> rows;
  std::vector<uint32_t> seeds;
  for (int e = 0; e < envs; ++e) {
    // Environment e: the first seed 1000 + e + 100 k whose clutter leaves both configurations
    // with clearance > delta + 1 (so that every planner may start; a path need not exist).
    uint32_t seed = 0;
    for (int k = 0; k < 50; ++k) {
      seed = static_cast<uint32_t>(1000 + e + 100 * k);
      if (auto st = p->SetScene(ilot::scene::RandomClutter(seed, clutter), 1.5); !st.ok()) {
        std::fprintf(stderr, "planners bench: %s\n", st.ToString().c_str());
        return 1;
      }
      const auto& g = p->maps().grid;
      if (g.distance[static_cast<size_t>(g.CellAtJoints(qa))] > 3.0f &&
          g.distance[static_cast<size_t>(g.CellAtJoints(qb))] > 3.0f) {
        break;
      }
    }
    seeds.push_back(seed);
    for (const char* planner : kPlanners) {
      for (int dir = 0; dir < 2; ++dir) {
        Row row{.env = e,
                .seed = seed,
                .planner = planner,
                .direction = dir == 0 ? "a_to_b" : "b_to_a",
                .r = {}};
        auto r = p->Plan(dir == 0 ? qa : qb, dir == 0 ? qb : qa,
                         {.planner = planner,
                          .delta = 2.0,
                          .sampling_time_s = 1.0,
                          .seed = static_cast<uint32_t>(1 + e)});
        if (!r.ok()) {
          std::fprintf(stderr, "planners bench: %s\n", r.status().ToString().c_str());
          return 1;
        }
        row.r = *std::move(r);
        if (!env_png.empty() && dir == 0) {
          auto skel = p->Skeleton(2.0);
          const auto& g = p->maps().grid;
          std::filesystem::create_directories(env_png);
          const std::string file = absl::StrFormat("%s/env%02d-%s.png", env_png, e, planner);
          if (auto st = ilot::scene::RenderCSpacePng(
                  {.grid = &g,
                   .skeleton =
                       skel.ok() ? std::span<const uint8_t>(*skel) : std::span<const uint8_t>(),
                   .path = row.r.result.cells,
                   .start = g.CellAtJoints(qa),
                   .goal = g.CellAtJoints(qb),
                   .title = absl::StrFormat("env %d %s %.2f s", e, planner, row.r.travel_time_s)},
                  file);
              !st.ok()) {
            std::fprintf(stderr, "planners bench: %s\n", st.ToString().c_str());
          }
        }
        std::printf("%s\n", Json(row).c_str());
        std::fflush(stdout);
        rows.push_back(std::move(row));
      }
    }
  }
  // Summary: per env and planner, round-trip means.
  std::fprintf(stderr, "\n%-4s %-15s %5s %9s %9s %9s %8s %8s\n", "env", "planner", "found",
               "travel_s", "cumD_cs", "cumD_ws_m", "minD", "plan_ms");
  int clearance_wins = 0, clearance_envs = 0, time_wins = 0, time_envs = 0;
  for (int e = 0; e < envs; ++e) {
    std::map<std::string, std::array<double, 6>> m;  // found, travel, cum_cs, cum_ws, min, plan
    for (const Row& r : rows) {
      if (r.env != e) continue;
      auto& a = m[r.planner];
      a[0] += r.r.found ? 1 : 0;
      if (!r.r.found) continue;
      a[1] += r.r.travel_time_s;
      a[2] += r.r.cum_clearance_cspace;
      a[3] += r.r.cum_clearance_ws_m;
      a[4] = a[0] == 1 ? r.r.min_clearance_cells : std::min(a[4], r.r.min_clearance_cells);
      a[5] += r.r.plan_ms;
    }
    for (const char* planner : kPlanners) {
      auto& a = m[planner];
      const double n = std::max(1.0, a[0]);
      for (int k = 1; k < 6; ++k) {
        if (k != 4) a[k] /= n;
      }
      std::fprintf(stderr, "%-4d %-15s %3.0f/2 %9.3f %9.3f %9.4f %8.2f %8.2f\n", e, planner, a[0],
                   a[1], a[2], a[3], a[4], a[5]);
    }
    const auto &s = m["skeleton"], &ai = m["astar-inflated"], &rr = m["rrtconnect"];
    if (s[0] == 2) {
      ++clearance_envs;
      if (s[2] >= ai[2] && s[2] >= rr[2]) ++clearance_wins;
      if (ai[0] == 2) {
        ++time_envs;
        if (s[1] <= ai[1]) ++time_wins;
      }
    }
  }
  std::fprintf(stderr,
               "skeleton cum. C-space clearance >= every baseline in %d/%d envs; travel time <= "
               "astar-inflated in %d/%d envs\n",
               clearance_wins, clearance_envs, time_wins, time_envs);
  std::printf(
      "{\"bench\":\"planners\",\"summary\":true,\"envs\":%d,\"skeleton_clearance_best_envs\":%d,"
      "\"skeleton_faster_than_astar_envs\":%d,\"compared_envs\":%d,\"png\":\"%s\"}\n",
      envs, clearance_wins, time_wins, time_envs, png.c_str());
  Plot(rows, envs, png);
  std::fprintf(stderr, "wrote %s\n", png.c_str());
  return BaxterLine(quick);
}

const ilot::cli::Registrar kReg{
    "planners", "Figure 60: skeleton vs A*-inflated vs RRTConnect (SCARA), Baxter plan time",
    &RunPlannersBench};

}  // namespace
