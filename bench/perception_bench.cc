// ilot-bench perception [--quick] [--out DIR] [--scenario NAME] [--no-octomap]: the thesis Baxter
// cell (table in front of the robot, a person walking in, facing the robot and reaching over the
// table; LiDAR at 21 cm, two 640x480 ToF cameras above and behind the robot), simulated by
// ilot::sim and fused by ilot::perception::SemanticGrid (81x81x61 cells of 2.5 cm). Per scenario
// one JSON line: update time (median, p90; cpu_ms_per_frame_1thread: CPU time of the one-thread
// twin, robust to a loaded machine) vs OctoMap insertPointCloud on the same depth frames
// (same 2.5 cm, points bounded to the grid), human cell recall/precision vs simulator ground truth,
// frames until an entering person is labelled, id switches. Writes PNG/.ot renders of the last
// grid.
#include <octomap/OcTree.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ilot/perception/grid_export.h"
#include "ilot/perception/semantic_grid.h"
#include "ilot/sim/human.h"
#include "ilot/sim/scene.h"
#include "ilot/sim/sensors.h"
#include "ilot/util/cli.h"

namespace {

using ilot::grid::WorkspaceGrid;
using ilot::perception::CellLabel;
using ilot::perception::SemanticGrid;
using ilot::sim::Label;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// CPU time of the calling thread: the one-thread update's cost without the time it waits for a
// core (a loaded machine), for comparing builds.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

Eigen::Isometry3d At(double x, double y, double z) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  return *ilot::sim::CameraLookAt(eye, target);
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(
      static_cast<double>(v.size() - 1), std::floor(q * static_cast<double>(v.size()))))];
}

/// Static part of the Baxter cell: floor, table (background), a box on the table (obstacle).
ilot::sim::Scene StaticScene() {
  ilot::sim::Scene s;
  s.AddBox(At(1.0, 0.0, -0.05), {4.0, 4.0, 0.05}, Label::kBackground, {110, 110, 110});
  s.AddBox(At(3.6, 0.0, 1.2), {0.1, 4.0, 1.2}, Label::kBackground, {190, 190, 170});   // wall
  s.AddBox(At(1.0, 0.0, 0.73), {0.3, 0.5, 0.02}, Label::kBackground, {150, 100, 60});  // top
  for (double x : {0.73, 1.27}) {
    for (double y : {-0.47, 0.47}) {
      s.AddCylinder(At(x, y, 0.355), 0.025, 0.355, Label::kBackground, {90, 90, 90});
    }
  }
  s.AddBox(At(0.95, 0.3, 0.83), {0.08, 0.08, 0.08}, Label::kObstacle, {200, 40, 40});
  s.AddBox(At(0.9, -0.3, 0.79), {0.1, 0.06, 0.04}, Label::kObstacle, {40, 160, 40});
  return s;
}

/// Baxter-like robot volumes at time t: pedestal, torso, head, a moving right arm.
std::vector<ilot::perception::Capsule> Robot(double t_s) {
  std::vector<ilot::perception::Capsule> r;
  r.push_back({{0.05, 0.0, 0.0}, {0.05, 0.0, 0.75}, 0.18});
  r.push_back({{0.05, 0.0, 0.8}, {0.05, 0.0, 1.2}, 0.17});
  r.push_back({{0.1, 0.0, 1.45}, {0.1, 0.0, 1.45}, 0.12});
  const double q = 0.6 * std::sin(0.8 * t_s);
  const Eigen::Vector3d shoulder(0.12, -0.25, 1.15);
  const Eigen::Vector3d elbow =
      shoulder + 0.37 * Eigen::Vector3d(std::cos(q), std::sin(q) - 0.3, -0.2).normalized();
  const Eigen::Vector3d wrist =
      elbow + 0.37 * Eigen::Vector3d(std::cos(q), 0.2 * std::sin(q), -0.5).normalized();
  r.push_back({shoulder, elbow, 0.07});
  r.push_back({elbow, wrist, 0.06});
  const Eigen::Vector3d lshoulder(0.12, 0.25, 1.15);
  r.push_back({lshoulder, lshoulder + Eigen::Vector3d(0.2, 0.1, -0.35), 0.07});
  return r;
}

struct Result {
  std::string scenario;
  int frames = 0;
  std::vector<double> update_ms, single_ms, single_cpu_ms, sim_ms, octomap_ms;
  double recall_sum = 0, precision_sum = 0, recall_volume_sum = 0;
  int recall_frames = 0, precision_frames = 0;
  int entry_frame = -1, labelled_frame = -1;
  double recall_after_2 = -1.0;
  int id_switches = 0, frames_tracked = 0, frames_visible = 0;
  std::size_t changes_sum = 0;
  int seen_free_max = 0, seen_robot_max = 0;
  // Per label, the share of seen human cells (averaged over frames with the person in view).
  double seen_share_sum[6] = {0, 0, 0, 0, 0, 0};
};

int RunScenario(const std::string& name, bool quick, bool octomap, const std::string& out_dir) {
  const WorkspaceGrid spec = WorkspaceGrid::Thesis({0.0, -1.0125, 0.0});
  // The grid under test (GridParams' default threads) and a one-thread twin fed the same
  // frames: the thread speedup measured in the same run.
  SemanticGrid grid(spec);
  ilot::perception::GridParams one_thread;
  one_thread.threads = 1;
  SemanticGrid single(spec, one_thread);
  const ilot::sim::Scene base = StaticScene();

  // Sensors.
  const ilot::sim::PinholeIntrinsics K{525.0, 525.0, 319.5, 239.5, 640, 480};
  std::vector<ilot::sim::DepthCamera> cams;
  std::uint64_t seed = 1;
  for (double y : {-0.7, 0.7}) {
    const Eigen::Isometry3d X_WC = LookAt({-0.35, y, 2.2}, {1.35, -0.3 * y, 0.6});
    cams.emplace_back(ilot::sim::DepthCameraConfig{.K = K,
                                                   .X_WC = X_WC,
                                                   .max_range_m = 6.0,
                                                   .noise_stddev_m = 0.005,
                                                   .dropout_probability = 0.01,
                                                   .seed = seed++});
    for (SemanticGrid* g : {&grid, &single})
      g->AddCamera({K.fx, K.fy, K.cu, K.cv, K.width, K.height, X_WC, 6.0});
  }
  ilot::sim::LidarConfig lc{.X_WL = At(0.3, 0.0, 0.21), .noise_stddev_m = 0.01, .seed = 7};
  ilot::sim::Lidar lidar(lc);
  for (SemanticGrid* g : {&grid, &single}) {
    g->AddLidar(
        {lc.X_WL, lc.angle_min_rad, lc.angle_increment_rad, lc.num_beams(), lc.max_range_m});
  }

  // Background: cells of background primitives grown by 2.6 cells (grazing thickening).
  // Beyond half a cell diagonal of a solid the background is margin (a person's cells may take it).
  std::vector<std::uint32_t> bg, margin;
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    if (base.FindContaining(spec.Center(c), Label::kBackground, 2.6 * spec.cell_m) >= 0) {
      bg.push_back(c);
      if (base.FindContaining(spec.Center(c), Label::kBackground, 0.87 * spec.cell_m) < 0)
        margin.push_back(c);
    }
  }
  if (!grid.SetBackground(bg, margin).ok() || !single.SetBackground(bg, margin).ok()) return 1;

  // The person.
  std::unique_ptr<ilot::sim::Behaviour> person;
  if (name == "baxter-table") {
    auto seq = std::make_unique<ilot::sim::Sequence>();
    ilot::sim::WalkWaypoints walk({{3.3, 0.5}, {2.6, 0.2}, {1.75, 0.0}}, 1.0, false, M_PI);
    const double walk_s = walk.duration_s();
    seq->Then(std::make_unique<ilot::sim::WalkWaypoints>(walk), walk_s)
        .Then(std::make_unique<ilot::sim::StandAndReach>(Eigen::Vector2d(1.75, 0.0), M_PI, 2.5, 1.5,
                                                         false),
              1e9);
    person = std::move(seq);
  } else {  // baxter-table-wander
    person = std::make_unique<ilot::sim::RandomWander>(
        std::vector<Eigen::Vector2d>{{1.55, -0.9}, {2.4, -0.9}, {2.4, 0.9}, {1.55, 0.9}}, 0.8, 11);
  }

  const int frames = quick ? 45 : 120;
  const double dt = 1.0 / 15.0;
  const int octomap_every = quick ? 15 : 12;
  octomap::OcTree octree(spec.cell_m);
  const Eigen::Vector3d lo = spec.origin_0;
  const Eigen::Vector3d hi =
      lo + spec.cell_m * Eigen::Vector3d(spec.dims[0], spec.dims[1], spec.dims[2]);

  Result res;
  res.scenario = name;
  int last_id = -1;
  for (int f = 0; f < frames; ++f) {
    const double t = f * dt;
    ilot::sim::Scene scene = base;
    const std::vector<ilot::perception::Capsule> robot = Robot(t);
    for (const auto& c : robot)
      scene.AddCapsule(c.a_W, c.b_W, c.radius_m, Label::kRobot, {40, 40, 40});
    const ilot::sim::HumanPose pose = person->PoseAt(t);
    ilot::sim::AddHuman(&scene, pose, 0, {60, 90, 200});

    const auto t0 = Clock::now();
    std::vector<ilot::sim::DepthImage> depth;
    for (auto& c : cams) depth.push_back(c.Render(scene));
    const ilot::sim::LidarScan scan = lidar.Render(scene);
    res.sim_ms.push_back(Ms(Clock::now() - t0));

    ilot::perception::FrameInput in;
    in.stamp_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    for (std::size_t i = 0; i < depth.size(); ++i) {
      in.depth.push_back({static_cast<int>(i), depth[i].depth_m, nullptr});
    }
    in.lidar.push_back({0, scan.ranges_m});
    in.robot_W = robot;
    const auto t1 = Clock::now();
    auto up = grid.Update(in);
    res.update_ms.push_back(Ms(Clock::now() - t1));
    const auto t_single = Clock::now();
    const double cpu0 = ThreadCpuMs();
    const bool single_ok = single.Update(in).ok();
    res.single_ms.push_back(Ms(Clock::now() - t_single));
    res.single_cpu_ms.push_back(ThreadCpuMs() - cpu0);
    if (!single_ok) return 1;
    if (!up.ok()) {
      std::fprintf(stderr, "update failed: %s\n", std::string(up.status().message()).c_str());
      return 1;
    }
    res.changes_sum += up->changes.size();

    // OctoMap on the same frames.
    if (octomap && f % octomap_every == octomap_every - 1) {
      double ms = 0;
      for (std::size_t i = 0; i < cams.size(); ++i) {
        const auto& cfg = cams[i].config();
        octomap::Pointcloud cloud;
        for (int v = 0; v < K.height; ++v) {
          for (int u = 0; u < K.width; ++u) {
            const double z = depth[i].at(u, v);
            if (z <= 0) continue;
            const Eigen::Vector3d p =
                cfg.X_WC * Eigen::Vector3d((u - K.cu) / K.fx * z, (v - K.cv) / K.fy * z, z);
            if ((p.array() < lo.array()).any() || (p.array() >= hi.array()).any()) continue;
            cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                            static_cast<float>(p.z()));
          }
        }
        const Eigen::Vector3d o = cfg.X_WC.translation();
        const auto t2 = Clock::now();
        octree.insertPointCloud(
            cloud, octomap::point3d(static_cast<float>(o.x()), static_cast<float>(o.y()),
                                    static_cast<float>(o.z())));
        ms += Ms(Clock::now() - t2);
      }
      res.octomap_ms.push_back(ms);
    }

    // Ground truth: visible human cells (noise-free ray endpoints on a person).
    std::vector<std::uint8_t> visible(spec.Cells(), 0);
    std::size_t n_visible = 0, hit_visible = 0, free_visible = 0;
    std::size_t by_label[6] = {0, 0, 0, 0, 0, 0};
    for (const auto& cam : cams) {
      ilot::sim::DepthImage truth;
      std::vector<int> prim;
      cam.RenderTruth(scene, &truth, &prim);
      const auto& cfg = cam.config();
      for (int v = 0; v < K.height; ++v) {
        for (int u = 0; u < K.width; ++u) {
          const int pi = prim[static_cast<std::size_t>(v) * K.width + u];
          if (pi < 0 || scene.primitives()[pi].label != Label::kHuman) continue;
          const double z = truth.at(u, v);
          const auto c = spec.CellOf(
              cfg.X_WC * Eigen::Vector3d((u - K.cu) / K.fx * z, (v - K.cv) / K.fy * z, z));
          if (!c || visible[*c] || grid.label(*c) == CellLabel::kBackground) continue;
          visible[*c] = 1;
          ++n_visible;
          hit_visible += grid.label(*c) == CellLabel::kHuman;
          free_visible += grid.label(*c) == CellLabel::kFree;
          ++by_label[static_cast<int>(grid.label(*c))];
        }
      }
    }
    std::size_t labelled = 0, labelled_on_body = 0, volume = 0, volume_hit = 0;
    for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
      const bool human = grid.label(c) == CellLabel::kHuman;
      const bool want = human || (f % 5 == 0);
      if (!want) continue;
      const Eigen::Vector3d p = spec.Center(c);
      if (human) {
        ++labelled;
        const bool on = scene.FindContaining(p, Label::kHuman, 2 * spec.cell_m) >= 0;
        labelled_on_body += on;
      }
      if (f % 5 == 0 && scene.FindContaining(p, Label::kHuman, 0.0) >= 0) {
        ++volume;
        volume_hit += human;
      }
    }
    const bool in_view = n_visible >= 50;
    if (in_view) {
      ++res.frames_visible;
      const double recall = static_cast<double>(hit_visible) / static_cast<double>(n_visible);
      res.recall_sum += recall;
      ++res.recall_frames;
      res.seen_free_max = std::max(res.seen_free_max, static_cast<int>(free_visible));
      res.seen_robot_max = std::max(
          res.seen_robot_max, static_cast<int>(by_label[static_cast<int>(CellLabel::kRobot)]));
      for (int l = 0; l < 6; ++l) {
        res.seen_share_sum[l] += static_cast<double>(by_label[l]) / static_cast<double>(n_visible);
      }
      if (res.entry_frame < 0) res.entry_frame = f;
      if (f == res.entry_frame + 1) res.recall_after_2 = recall;
      if (res.labelled_frame < 0 && recall >= 0.5) res.labelled_frame = f;
      if (volume > 0)
        res.recall_volume_sum += static_cast<double>(volume_hit) / static_cast<double>(volume);
    }
    if (labelled > 0) {
      res.precision_sum += static_cast<double>(labelled_on_body) / static_cast<double>(labelled);
      ++res.precision_frames;
    }
    // Identity: the track nearest the true position (within 0.5 m).
    int id = -1;
    double best = 0.5;
    for (const auto& p : up->people) {
      const double d = (p.position_W - pose.position_W).norm();
      if (d < best) best = d, id = p.id;
    }
    if (id >= 0) {
      ++res.frames_tracked;
      if (last_id >= 0 && id != last_id) ++res.id_switches;
      last_id = id;
    }
    res.frames = f + 1;
  }

  std::filesystem::create_directories(out_dir);
  const std::string stem = out_dir + "/" + name;
  (void)ilot::perception::WritePng(ilot::perception::RenderTopView(grid, 4), stem + "_top.png");
  (void)ilot::perception::WritePng(ilot::perception::RenderSlices(grid, {9, 30, 50}, 4),
                                   stem + "_slices.png");
  (void)ilot::perception::WriteColorOcTree(grid, stem + ".ot");

  const int volume_frames = std::max(1, (res.recall_frames + 4) / 5);
  std::printf(
      "{\"scenario\":\"%s\",\"cells\":%zu,\"sensors\":\"2x ToF 640x480 + 2-D LiDAR %d beams\","
      "\"frames\":%d,\"ms_per_frame\":%.3f,\"ms_p90\":%.3f,\"threads\":%d,\"ms_per_frame_1thread\":"
      "%.3f,\"cpu_ms_per_frame_1thread\":%.3f,"
      "\"thread_speedup\":%.2f,\"octomap_ms_per_frame\":%.1f,"
      "\"octomap_frames\":%zu,\"speedup_vs_octomap\":%.1f,\"sim_ms_per_frame\":%.2f,"
      "\"human_recall\":%.3f,\"human_recall_after_2_frames\":%.3f,"
      "\"human_recall_volume\":%.3f,\"human_precision\":%.3f,\"seen_human_cells_free_max\":%d,"
      "\"seen_human_cells_robot_max\":%d,"
      "\"frames_to_label\":%d,\"id_switches\":%d,\"frames_tracked\":%d,\"frames_visible\":%d,"
      "\"changes_per_frame\":%.0f,\"seen_human_share\":{\"unknown\":%.3f,\"free\":%.4f,"
      "\"robot\":%.3f,\"obstacle\":%.3f}}\n",
      name.c_str(), spec.Cells(), lc.num_beams(), res.frames, Percentile(res.update_ms, 0.5),
      Percentile(res.update_ms, 0.9), grid.params().threads, Percentile(res.single_ms, 0.5),
      Percentile(res.single_cpu_ms, 0.5),
      Percentile(res.single_ms, 0.5) / std::max(1e-9, Percentile(res.update_ms, 0.5)),
      Percentile(res.octomap_ms, 0.5), res.octomap_ms.size(),
      Percentile(res.octomap_ms, 0.5) / std::max(1e-9, Percentile(res.update_ms, 0.5)),
      Percentile(res.sim_ms, 0.5), res.recall_frames ? res.recall_sum / res.recall_frames : 0.0,
      res.recall_after_2, res.recall_volume_sum / volume_frames,
      res.precision_frames ? res.precision_sum / res.precision_frames : 0.0, res.seen_free_max,
      res.seen_robot_max,
      (res.entry_frame >= 0 && res.labelled_frame >= 0) ? res.labelled_frame - res.entry_frame + 1
                                                        : -1,
      res.id_switches, res.frames_tracked, res.frames_visible,
      static_cast<double>(res.changes_sum) / std::max(1, res.frames),
      res.seen_share_sum[0] / std::max(1, res.recall_frames),
      res.seen_share_sum[1] / std::max(1, res.recall_frames),
      res.seen_share_sum[2] / std::max(1, res.recall_frames),
      res.seen_share_sum[5] / std::max(1, res.recall_frames));
  std::fflush(stdout);
  return 0;
}

int RunPerceptionBench(const ilot::cli::Args& args) {
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const std::string out = ilot::cli::FlagOr(args, "--out", "/tmp/ilot-perception");
  const bool octomap = !ilot::cli::HasFlag(args, "--no-octomap");
  const std::string only = ilot::cli::FlagOr(args, "--scenario", "");
  int rc = 0;
  for (const char* s : {"baxter-table", "baxter-table-wander"}) {
    if (only.empty() || only == s) rc |= RunScenario(s, quick, octomap, out);
  }
  return rc;
}

const ilot::cli::Registrar kReg{
    "perception", "semantic grid vs OctoMap on the simulated Baxter cell", &RunPerceptionBench};

}  // namespace
