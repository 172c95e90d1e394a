// `ilotctl scenario`: run a cell scenario through the simulator and the semantic grid.
//   ilotctl scenario render --scenario scenarios/baxter-table.yaml --out DIR [--seconds S]
//                           [--record RUN.ilotlog]
//   ilotctl scenario replay --log RUN.ilotlog --out DIR
// Writes DIR/<name>_top.png (top view by label), DIR/<name>_slices.png (horizontal slices at
// the LiDAR height, 0.8 m and 1.2 m), DIR/<name>.ot (OctoMap ColorOcTree, octovis), one
// DIR/<name>_<sensor>.png per camera (last depth / RGB image) and prints a JSON summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>

#include "ilot/perception/grid_export.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/scenario/perception_rig.h"
#include "ilot/scenario/rawlog.h"
#include "ilot/scenario/scenario.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"

namespace {

using ilot::perception::CellLabel;
using ilot::sensors::SensorBundle;
using ilot::sensors::SensorKind;

struct Stats {
  int bundles = 0, updates = 0;
  std::size_t changes = 0;
  double update_ms = 0;
  double min_distance_m = std::numeric_limits<double>::infinity();
  bool contact = false, human_in_robot_only = false;
  std::vector<ilot::sensors::SensorFrame> last_image;  // per sensor
};

int Fail(const absl::Status& st) {
  std::fprintf(stderr, "ilotctl scenario: %s\n", std::string(st.message()).c_str());
  return 1;
}

absl::Status Feed(ilot::scenario::PerceptionRig& rig, const SensorBundle& b, Stats* s) {
  ++s->bundles;
  const ilot::util::Clock& clock = ilot::util::RealClock::Instance();
  const int64_t t0 = clock.MonotonicNs();
  auto up = rig.Feed(b);
  if (!up.ok()) return up.status();
  if (*up) {
    s->update_ms += clock.MsSince(t0);
    ++s->updates;
    s->changes += (*up)->changes.size();
  }
  for (const auto& f : b.frames) {
    if (f.kind == SensorKind::kLidar) continue;
    if (s->last_image.size() <= static_cast<std::size_t>(f.sensor))
      s->last_image.resize(f.sensor + 1);
    s->last_image[static_cast<std::size_t>(f.sensor)] = f;
  }
  return absl::OkStatus();
}

absl::Status WriteOutputs(const ilot::scenario::Scenario& sc,
                          const ilot::scenario::PerceptionRig& rig, const Stats& s,
                          const std::string& out_dir, double seconds) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return absl::PermissionDeniedError(out_dir + ": " + ec.message());
  const auto& grid = rig.grid();
  const auto& spec = grid.spec();
  const std::string stem = out_dir + "/" + sc.name;
  std::vector<double> heights;
  for (const auto& sensor : sc.sensors) {
    if (sensor.kind == SensorKind::kLidar) heights.push_back(sensor.lidar.X_WL.translation().z());
  }
  heights.push_back(0.8);
  heights.push_back(1.2);
  std::vector<int> ks;
  for (double z : heights) {
    // Heights above the cell floor; the grid is in the robot base frame (never tilted).
    const double z0 = (rig.X_0W() * Eigen::Vector3d(0, 0, z)).z();
    const int k = static_cast<int>(std::floor((z0 - spec.origin_0.z()) / spec.cell_m));
    if (k >= 0 && k < spec.dims[2] && std::find(ks.begin(), ks.end(), k) == ks.end())
      ks.push_back(k);
  }
  const int scale = spec.dims[0] > 90 ? 3 : 4;
  if (auto st = ilot::perception::WritePng(ilot::perception::RenderTopView(grid, scale),
                                           stem + "_top.png");
      !st.ok())
    return st;
  if (!ks.empty()) {
    if (auto st = ilot::perception::WritePng(ilot::perception::RenderSlices(grid, ks, scale),
                                             stem + "_slices.png");
        !st.ok())
      return st;
  }
  if (auto st = ilot::perception::WriteColorOcTree(grid, stem + ".ot"); !st.ok()) return st;
  for (std::size_t i = 0; i < s.last_image.size(); ++i) {
    const auto& f = s.last_image[i];
    cv::Mat img;
    if (f.kind == SensorKind::kRgb && !f.bgr.empty()) {
      img = f.bgr;
    } else if (f.kind == SensorKind::kTof && !f.depth.depth_m.empty()) {
      cv::Mat depth(f.depth.height, f.depth.width, CV_32F,
                    const_cast<float*>(f.depth.depth_m.data()));
      cv::Mat grey;
      depth.convertTo(grey, CV_8U, 255.0 / sc.sensors[i].tof.max_range_m);
      cv::applyColorMap(grey, img, cv::COLORMAP_JET);
      img.setTo(cv::Scalar(0, 0, 0), depth == 0);
    } else {
      continue;
    }
    if (auto st = ilot::perception::WritePng(img, stem + "_" + sc.sensors[i].name + ".png");
        !st.ok())
      return st;
  }
  std::printf(
      "{\"scenario\":\"%s\",\"seconds\":%.2f,\"bundles\":%d,\"grid_updates\":%d,"
      "\"ms_per_update\":%.2f,\"changes\":%zu,\"cells\":%zu,\"unknown\":%zu,\"free\":%zu,"
      "\"robot\":%zu,\"background\":%zu,\"human\":%zu,\"obstacle\":%zu,\"people\":%zu,"
      "\"min_human_robot_distance_m\":%.3f,\"contact\":%s,\"human_in_robot_only_zone\":%s,"
      "\"out\":\"%s\"}\n",
      sc.name.c_str(), seconds, s.bundles, s.updates, s.updates ? s.update_ms / s.updates : 0.0,
      s.changes, spec.Cells(), grid.Count(CellLabel::kUnknown), grid.Count(CellLabel::kFree),
      grid.Count(CellLabel::kRobot), grid.Count(CellLabel::kBackground),
      grid.Count(CellLabel::kHuman), grid.Count(CellLabel::kObstacle), grid.people().size(),
      std::isfinite(s.min_distance_m) ? s.min_distance_m : -1.0, s.contact ? "true" : "false",
      s.human_in_robot_only ? "true" : "false", stem.c_str());
  return absl::OkStatus();
}

int Render(const ilot::cli::Args& args) {
  const std::string path = ilot::cli::FlagOr(args, "--scenario", "");
  const std::string out = ilot::cli::FlagOr(args, "--out", "");
  if (path.empty() || out.empty()) {
    std::fprintf(stderr, "ilotctl scenario render: --scenario and --out are required\n");
    return 2;
  }
  const absl::StatusOr<double> seconds_flag = ilot::cli::FlagDouble(args, "--seconds", 4.0);
  if (!seconds_flag.ok())
    return ilot::cli::UsageError("ilotctl scenario render", seconds_flag.status());
  const double seconds = *seconds_flag;
  if (!(seconds > 0) || seconds > 3600) {
    std::fprintf(stderr, "ilotctl scenario render: --seconds must be a number in (0, 3600]\n");
    return 2;
  }
  auto sc = ilot::scenario::Scenario::Load(path);
  if (!sc.ok()) return Fail(sc.status());
  auto sim = ilot::scenario::CellSimulator::Create(*sc);
  if (!sim.ok()) return Fail(sim.status());
  auto rig = ilot::scenario::PerceptionRig::Create(*sc);
  if (!rig.ok()) return Fail(rig.status());
  std::unique_ptr<ilot::scenario::RawlogWriter> log;
  if (auto rec = ilot::cli::Flag(args, "--record")) {
    auto w = ilot::scenario::RawlogWriter::Create(*rec, *sc);
    if (!w.ok()) return Fail(w.status());
    log = *std::move(w);
  }
  Stats s;
  const int steps = static_cast<int>(std::ceil(seconds / 0.05));
  for (int i = 0; i < steps; ++i) {
    for (const SensorBundle& b : (*sim)->Step(0.05)) {
      if (log) {
        if (auto st = log->Write(b); !st.ok()) return Fail(st);
      }
      if (auto st = Feed(**rig, b, &s); !st.ok()) return Fail(st);
    }
    const auto gt = (*sim)->Truth();
    s.min_distance_m = std::min(s.min_distance_m, gt.min_human_robot_distance_m);
    s.contact |= gt.contact;
    s.human_in_robot_only |= gt.human_in_robot_only_zone;
  }
  if (log) {
    if (auto st = log->Close(); !st.ok()) return Fail(st);
  }
  if (auto st = WriteOutputs(*sc, **rig, s, out, seconds); !st.ok()) return Fail(st);
  return 0;
}

int Replay(const ilot::cli::Args& args) {
  const std::string path = ilot::cli::FlagOr(args, "--log", "");
  const std::string out = ilot::cli::FlagOr(args, "--out", "");
  if (path.empty() || out.empty()) {
    std::fprintf(stderr, "ilotctl scenario replay: --log and --out are required\n");
    return 2;
  }
  auto reader = ilot::scenario::RawlogReader::Open(path);
  if (!reader.ok()) return Fail(reader.status());
  auto sc = (*reader)->LoadScenario();
  if (!sc.ok()) return Fail(sc.status());
  auto rig = ilot::scenario::PerceptionRig::Create(*sc);
  if (!rig.ok()) return Fail(rig.status());
  Stats s;
  std::int64_t last_ns = 0;
  for (;;) {
    auto b = (*reader)->Next();
    if (!b.ok()) return Fail(b.status());
    if (!*b) break;
    last_ns = (*b)->stamp_ns;
    if (auto st = Feed(**rig, **b, &s); !st.ok()) return Fail(st);
  }
  if (auto st = WriteOutputs(*sc, **rig, s, out, static_cast<double>(last_ns) * 1e-9); !st.ok())
    return Fail(st);
  return 0;
}

int RunScenario(const ilot::cli::Args& args) {
  const ilot::cli::Args pos = ilot::cli::Positionals(args, {"--help", "-h"});
  if (pos.empty() || ilot::cli::HasFlag(args, "--help") || ilot::cli::HasFlag(args, "-h")) {
    std::fprintf(stderr,
                 "usage: ilotctl scenario render --scenario FILE --out DIR [--seconds S] "
                 "[--record RUN.ilotlog]\n"
                 "       ilotctl scenario replay --log RUN.ilotlog --out DIR\n"
                 "  simulates the cell (or replays a recording) into the semantic grid; writes\n"
                 "  <name>_top.png, <name>_slices.png, <name>.ot, per-camera PNGs, JSON summary\n");
    return pos.empty() ? 2 : 0;
  }
  if (pos[0] == "render") return Render(args);
  if (pos[0] == "replay") return Replay(args);
  std::fprintf(stderr, "ilotctl scenario: unknown sub-command '%s' (render, replay)\n",
               pos[0].c_str());
  return 2;
}

const ilot::cli::Registrar kReg{
    "scenario", "simulate or replay a cell scenario into the semantic grid", &RunScenario};

}  // namespace
