// `ilotctl plan`: offline planning in a static scene (ilot::scene::OfflinePipeline).
//   ilotctl plan --robot FILE --scene FILE --start q... --goal q... [--planner skeleton|
//     astar-inflated|rrtconnect|prm] [--delta 2] [--kh 1.5] [--lut FILE] [--grid SPEC]
//     [--time S] [--seed N] [--raw-skeleton] [--json] [--png FILE]
//     [--near] [--approach dx,dy,dz,distance_m] [--margin M]
// --near / --approach: planning next to surfaces (planning::PlanToStation): a start or goal in
// C-obstacle cells but clear by --margin (exact, FCL) is connected to a free cell; --approach
// reaches the goal along a straight Cartesian line (direction in the robot base frame, distance
// in m) from its pre-grasp pose. Prints every segment with its exact clearance.
// q: one value per planning joint, degrees (revolute) / metres (prismatic), comma or space
// separated. Scene format and output fields: scenes/README.md.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "ilot/lut/lut_request.h"
#include "ilot/planning/grid_planners.h"
#include "ilot/planning/near.h"
#include "ilot/scene/pipeline.h"
#include "ilot/scene/render.h"
#include "ilot/util/cli.h"

namespace {

constexpr char kUsage[] =
    "usage: ilotctl plan --robot FILE --scene FILE --start q... --goal q...\n"
    "         [--planner skeleton|astar-inflated|rrtconnect|prm] [--delta 2] [--kh 1.5]\n"
    "         [--lut FILE] [--grid ox,oy,oz,cell,nx,ny,nz] [--time 1.0] [--seed 1] "
    "[--raw-skeleton]\n"
    "         [--json] [--png FILE] [--near] [--approach dx,dy,dz,dist_m] [--margin 0.02]\n"
    "  --near: starts / goals in C-obstacle cells but clear by --margin m (exact check) are\n"
    "    connected to a free C-cell; --approach: the goal is reached along a straight line\n"
    "    (direction in the base frame, distance m) from its pre-grasp; prints the segments\n"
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

/// --near / --approach: PlanToStation on the pipeline's maps, exact checks against the scene's
/// objects (humans included) and its voxel cells.
int RunNear(const ilot::cli::Args& args, const ilot::scene::OfflinePipeline& pipeline,
            const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
            const std::vector<double>& approach_values) {
  namespace pl = ilot::planning;
  pl::NearOptions o;
  const absl::StatusOr<double> margin = ilot::cli::FlagDouble(args, "--margin", o.margin_m);
  if (!margin.ok()) return ilot::cli::UsageError("ilotctl plan", margin.status());
  if (!(*margin >= 0.0 && *margin <= 1.0)) {
    return ilot::cli::UsageError("ilotctl plan",
                                 absl::InvalidArgumentError("--margin must be in [0, 1] m"));
  }
  o.margin_m = *margin;
  std::optional<pl::Approach> approach;
  if (!approach_values.empty()) {
    if (approach_values.size() != 4) {
      return ilot::cli::UsageError(
          "ilotctl plan", absl::InvalidArgumentError("--approach needs dx,dy,dz,distance_m"));
    }
    approach =
        pl::Approach{.direction_0 = {approach_values[0], approach_values[1], approach_values[2]},
                     .distance_m = approach_values[3]};
    if (!(approach->direction_0.norm() > 1e-9) || !(approach->distance_m > 0.0) ||
        approach->distance_m > 1.0) {
      return ilot::cli::UsageError(
          "ilotctl plan",
          absl::InvalidArgumentError(
              "--approach: the direction must be non-zero and the distance in (0, 1] m"));
    }
  }
  pl::ExactChecker exact(pipeline.robot());
  std::vector<ilot::robot::Shape> shapes;
  for (const auto& obj : pipeline.scene().objects) shapes.push_back(obj.shape);
  exact.SetStatic(shapes);
  if (auto st = exact.SetCells(pipeline.grid(), pipeline.labels(), /*skip_explained=*/true);
      !st.ok())
    return Fail(st);
  pl::SkeletonAStar planner({.skeleton = {.delta = 2.0}});
  const pl::StationPlan p =
      pl::PlanToStation(planner, pipeline.maps().grid, exact, exact, start, goal, approach, o);
  const bool found = p.plan.status == pl::PlanStatus::kSuccess;
  auto deg = [&](const Eigen::VectorXd& q) {
    std::string out;
    for (int a = 0; a < q.size(); ++a) {
      const bool prismatic = pipeline.robot().joints()[static_cast<size_t>(a)].type ==
                             ilot::robot::JointType::kPrismatic;
      absl::StrAppendFormat(&out, "%s%.2f", a ? "," : "", prismatic ? q[a] : q[a] * 180 / M_PI);
    }
    return out;
  };
  auto clearance = [](double c) {
    return std::isinf(c) ? std::string("null") : absl::StrFormat("%.4f", c);
  };
  std::vector<pl::NearSegment> segments = p.plan.segments;
  if (found && approach) segments.push_back(p.approach.retreat);
  if (ilot::cli::HasFlag(args, "--json")) {
    std::string segs;
    for (const pl::NearSegment& s : segments) {
      absl::StrAppendFormat(&segs,
                            "%s{\"kind\":\"%s\",\"points\":%zu,\"from\":[%s],\"to\":[%s],"
                            "\"min_clearance_m\":%s,\"min_clearance_cells\":%.3f,"
                            "\"speed_scale\":%.3f}",
                            segs.empty() ? "" : ",", pl::SegmentKindName(s.kind), s.joints.size(),
                            deg(s.joints.front()), deg(s.joints.back()),
                            clearance(s.min_clearance_m), s.min_clearance_cells, s.speed_scale);
    }
    std::printf(
        "{\"near\":true,\"found\":%s,\"reason\":\"%s\",\"detail\":\"%s\","
        "\"start_connected\":%s,\"goal_connected\":%s,\"candidates_tried\":%d,"
        "\"plan_ms\":%.3f,\"segments\":[%s]}\n",
        found ? "true" : "false", std::string(pl::PlanStatusName(p.plan.status)).c_str(),
        absl::CEscape(p.plan.detail).c_str(), p.plan.start_connected ? "true" : "false",
        p.plan.goal_connected ? "true" : "false", p.plan.candidates_tried, p.plan.plan_time_s * 1e3,
        segs.c_str());
  } else {
    std::printf("near: %s%s%s (plan %.1f ms, %d connecting cells tried)\n",
                std::string(pl::PlanStatusName(p.plan.status)).c_str(),
                p.plan.detail.empty() ? "" : ": ", p.plan.detail.c_str(), p.plan.plan_time_s * 1e3,
                p.plan.candidates_tried);
    for (const pl::NearSegment& s : segments) {
      std::printf(
          "  %-13s %4zu points  [%s] -> [%s]  exact clearance %s m  D min %.2f cells  "
          "speed x%.2f\n",
          std::string(pl::SegmentKindName(s.kind)).c_str(), s.joints.size(),
          deg(s.joints.front()).c_str(), deg(s.joints.back()).c_str(),
          std::isinf(s.min_clearance_m) ? "(C-space margin)"
                                        : absl::StrFormat("%.4f", s.min_clearance_m).c_str(),
          s.min_clearance_cells, s.speed_scale);
    }
  }
  return found ? 0 : 3;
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
  std::vector<double> approach_values;
  const bool has_approach = Values(args, "--approach", approach_values);
  if (ilot::cli::HasFlag(args, "--approach") && !has_approach) {
    std::fprintf(stderr, "ilotctl plan: --approach needs dx,dy,dz,distance_m\n%s", kUsage);
    return 2;
  }
  if (has_approach || ilot::cli::HasFlag(args, "--near")) {
    return RunNear(args, *pipeline, *start, *goal, approach_values);
  }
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
