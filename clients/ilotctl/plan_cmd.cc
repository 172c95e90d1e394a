// `ilotctl plan`: offline planning in a static scene (ilot::scene::OfflinePipeline).
//   ilotctl plan --robot FILE --scene FILE --start q... --goal q... [--planner skeleton|
//     astar-inflated|rrtconnect|prm] [--delta 2] [--kh 1.5] [--lut FILE] [--grid SPEC]
//     [--time S] [--seed N] [--raw-skeleton] [--json] [--png FILE]
// q: one value per planning joint, degrees (revolute) / metres (prismatic), comma or space
// separated. Scene format and output fields: scenes/README.md.
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "ilot/lut/lut_request.h"
#include "ilot/scene/pipeline.h"
#include "ilot/scene/render.h"
#include "ilot/util/cli.h"

namespace {

constexpr char kUsage[] =
    "usage: ilotctl plan --robot FILE --scene FILE --start q... --goal q...\n"
    "         [--planner skeleton|astar-inflated|rrtconnect|prm] [--delta 2] [--kh 1.5]\n"
    "         [--lut FILE] [--grid ox,oy,oz,cell,nx,ny,nz] [--time 1.0] [--seed 1] "
    "[--raw-skeleton]\n"
    "         [--json] [--png FILE]\n"
    "  --raw-skeleton: the skeleton path as found, not pulled taut where that costs no speed\n"
    "  q: planning joints in degrees (revolute) / metres (prismatic), e.g. --start -110,70\n";

/// Values after `flag`: comma-separated and/or following tokens, up to the next "--" flag.
bool Values(const ilot::cli::Args& args, const std::string& flag, std::vector<double>& out) {
  for (size_t i = 0; i < args.size(); ++i) {
    std::vector<std::string> tokens;
    if (args[i].rfind(flag + "=", 0) == 0) {
      tokens.push_back(args[i].substr(flag.size() + 1));
    } else if (args[i] == flag) {
      for (size_t k = i + 1; k < args.size() && args[k].rfind("--", 0) != 0; ++k)
        tokens.push_back(args[k]);
    } else {
      continue;
    }
    for (const std::string& t : tokens) {
      const std::vector<std::string> parts = absl::StrSplit(t, ',', absl::SkipEmpty());
      for (const std::string& v : parts) {
        const absl::StatusOr<double> d = ilot::cli::ParseDouble(v, flag);
        if (!d.ok()) return false;
        out.push_back(*d);
      }
    }
    return !out.empty();
  }
  return false;
}

int Fail(const absl::Status& st) {
  std::fprintf(stderr, "ilotctl plan: %s\n", std::string(st.message()).c_str());
  return 1;
}

int RunPlan(const ilot::cli::Args& args) {
  using ilot::cli::Flag;
  using ilot::cli::FlagOr;
  if (ilot::cli::HasFlag(args, "--help") || ilot::cli::HasFlag(args, "-h")) {
    std::fputs(kUsage, stderr);
    return 0;
  }
  const std::string robot_path = FlagOr(args, "--robot", ""),
                    scene_path = FlagOr(args, "--scene", "");
  std::vector<double> start_user, goal_user;
  if (robot_path.empty() || scene_path.empty() || !Values(args, "--start", start_user) ||
      !Values(args, "--goal", goal_user)) {
    std::fprintf(stderr,
                 "ilotctl plan: --robot, --scene, --start and --goal are required (numbers)\n%s",
                 kUsage);
    return 2;
  }
  ilot::scene::PlanOptions opt;
  opt.planner = FlagOr(args, "--planner", "skeleton");
  const absl::StatusOr<double> delta = ilot::cli::FlagDouble(args, "--delta", 2.0);
  const absl::StatusOr<double> k_h = ilot::cli::FlagDouble(args, "--kh", 1.5);
  const absl::StatusOr<double> time_s = ilot::cli::FlagDouble(args, "--time", 1.0);
  const absl::StatusOr<int> seed = ilot::cli::FlagInt(args, "--seed", 1, 0);
  for (const absl::Status& st : {delta.status(), k_h.status(), time_s.status(), seed.status()}) {
    if (!st.ok()) return ilot::cli::UsageError("ilotctl plan", st);
  }
  opt.delta = *delta;
  opt.sampling_time_s = *time_s;
  opt.seed = static_cast<uint32_t>(*seed);
  opt.taut = !ilot::cli::HasFlag(args, "--raw-skeleton");
  auto robot = ilot::robot::RobotModel::Load(robot_path);
  if (!robot.ok()) return Fail(robot.status());
  std::optional<ilot::grid::WorkspaceGrid> grid;
  if (auto spec = Flag(args, "--grid")) {
    auto g = ilot::grid::ParseGrid(*spec);
    if (!g.ok()) return Fail(g.status());
    grid = *g;
  }
  auto scene = ilot::scene::Scene::Load(scene_path);
  if (!scene.ok()) return Fail(scene.status());
  auto start = ilot::scene::PlanningJointsFromUser(*robot, start_user);
  if (!start.ok()) return Fail(start.status());
  auto goal = ilot::scene::PlanningJointsFromUser(*robot, goal_user);
  if (!goal.ok()) return Fail(goal.status());
  auto pipeline =
      ilot::scene::OfflinePipeline::Create(*std::move(robot), grid, FlagOr(args, "--lut", ""));
  if (!pipeline.ok()) return Fail(pipeline.status());
  if (auto st = pipeline->SetScene(*std::move(scene), *k_h); !st.ok()) return Fail(st);
  auto report = pipeline->Plan(*start, *goal, opt);
  if (!report.ok()) return Fail(report.status());
  const auto& t = pipeline->timing();
  if (ilot::cli::HasFlag(args, "--json")) {
    std::string json = ilot::scene::ReportJson(*report, pipeline->robot(), /*waypoints=*/true);
    json.pop_back();
    std::printf("%s,\"lut\":\"%s\",\"voxelize_ms\":%.3f,\"project_ms\":%.3f,\"maps_ms\":%.3f}\n",
                json.c_str(), pipeline->lut_kind(), t.voxelize_ms, t.project_ms, t.maps_ms);
  } else {
    std::printf("%s: %s\n", report->planner.c_str(), report->reason.c_str());
    if (report->found) {
      std::printf(
          "  length %.3f rad, travel %.3f s, clearance min %.2f / cum %.2f cells, "
          "workspace min %.3f / cum %.3f m, plan %.2f ms (%zu waypoints)\n",
          report->length_rad, report->travel_time_s, report->min_clearance_cells,
          report->cum_clearance_cspace, report->min_clearance_ws_m, report->cum_clearance_ws_m,
          report->plan_ms, report->trajectory.waypoints.size());
    }
    std::printf("  voxelise %.2f ms, project %.2f ms (%s), maps %.2f ms\n", t.voxelize_ms,
                t.project_ms, pipeline->lut_kind(), t.maps_ms);
  }
  if (auto png = Flag(args, "--png")) {
    auto skel = pipeline->Skeleton(opt.delta);
    if (!skel.ok()) return Fail(skel.status());
    const auto& maps = pipeline->maps();
    ilot::scene::RenderInput in{.grid = &maps.grid,
                                .obstacle = pipeline->obstacle(),
                                .human = pipeline->human(),
                                .skeleton = *skel,
                                .path = report->result.cells,
                                .start = maps.grid.CellAtJoints(*start),
                                .goal = maps.grid.CellAtJoints(*goal),
                                .title = pipeline->robot().name() + " / " + pipeline->scene().name +
                                         " / " + opt.planner + " (" + report->reason + ")"};
    if (auto st = ilot::scene::RenderCSpacePng(in, *png); !st.ok()) return Fail(st);
    std::fprintf(stderr, "wrote %s\n", png->c_str());
  }
  return report->found ? 0 : 3;
}

const ilot::cli::Registrar kReg{
    "plan", "offline planning in a static scene file (scenes/README.md)", &RunPlan};

}  // namespace
