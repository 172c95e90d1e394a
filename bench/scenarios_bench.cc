// `ilot-bench scenarios [--quick] [--out DIR] [--scenario NAME]`: perception quality and speed on
// every shipped scenario (scenarios/*.yaml), the whole chain as it runs in the product:
// CellSimulator renders the scenario's sensors when due, PerceptionRig fuses them (robot-centred
// grid of the scenario), and the result is compared with the simulator's ground truth. One JSON
// line per scenario:
//   ms_per_frame / ms_p90   PerceptionRig::Feed of the bundles that carry depth or scans
//   labels.L.{precision,recall}  per-label cell scores on the cells the cameras see: the
//       noise-free end cell of a ray has the label of the primitive it hits (human, robot,
//       obstacle, background), the cells a ray crosses before it (up to 2 cells short) are
//       free; precision is over the seen cells predicted L, recall over the seen cells truly L
//   human_recall            = labels.human.recall; seen_human_cells_{free,robot}_max: worst frame;
//       seen_human_as_{robot,free,background}_share: the seen human cells labelled so
//   human_precision         human-labelled cells within 2 cells of a true body (all cells)
//   detection.{precision,recall}  tracked people vs true people inside the grid footprint,
//       matched within 0.5 m; id_switches: a true person's matched track id changing
//   time_to_label_ms        per person, from the first frame with >= 30 seen body cells to
//       the first with >= 50 % of them labelled human (mean over people, sim time)
//   octomap_ms_per_frame    OctoMap insertPointCloud of the same depth frames (every 20th),
//       points bounded to the grid box, same cell size
// Writes a top view and slices of the last grid per scenario into DIR.
#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/perception/grid_export.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/scenario/perception_rig.h"
#include "ilot/util/cli.h"

namespace {

using ilot::perception::CellLabel;
using ilot::sensors::SensorKind;
using Clock = std::chrono::steady_clock;
constexpr int kLabels = 6;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(
      static_cast<double>(v.size() - 1), std::floor(q * static_cast<double>(v.size()))))];
}

CellLabel FromSim(ilot::sim::Label l) {
  switch (l) {
    case ilot::sim::Label::kBackground:
      return CellLabel::kBackground;
    case ilot::sim::Label::kObstacle:
      return CellLabel::kObstacle;
    case ilot::sim::Label::kHuman:
      return CellLabel::kHuman;
    case ilot::sim::Label::kRobot:
      return CellLabel::kRobot;
  }
  return CellLabel::kUnknown;
}

/// Priority when several rays end in one cell with different truths: a person counts first.
int Rank(CellLabel l) {
  switch (l) {
    case CellLabel::kHuman:
      return 4;
    case CellLabel::kRobot:
      return 3;
    case CellLabel::kObstacle:
      return 2;
    case CellLabel::kBackground:
      return 1;
    default:
      return 0;
  }
}

struct PersonTrack {
  int last_id = -1;
  int switches = 0;
  double entry_s = -1.0, labelled_s = -1.0;
};

// A shipped scenario set up for the bench: the simulator, the perception rig, the ToF cameras
// again (rendered noise-free for the ground truth) and the grid box in frame 0.
struct ScenarioRun {
  std::string name;
  ilot::scenario::Scenario scenario;
  std::unique_ptr<ilot::scenario::CellSimulator> sim;
  std::unique_ptr<ilot::scenario::PerceptionRig> rig;
  std::vector<ilot::sim::DepthCamera> truth_cams;
  double max_rate = 0.0;  // the fastest sensor: one frame time per step
  int n_tof = 0, n_rgb = 0, n_lidar = 0;
  Eigen::Isometry3d X_W0, X_0W;
  Eigen::Vector3d box_lo, box_hi;  // the grid box, frame 0

  const ilot::perception::SemanticGrid& grid() const { return rig->grid(); }
  const ilot::grid::WorkspaceGrid& spec() const { return rig->grid().spec(); }
  /// (x, y) in frame 0 inside the grid's footprint.
  bool InFootprint(double x, double y) const {
    return x >= box_lo.x() && y >= box_lo.y() && x < box_hi.x() && y < box_hi.y();
  }
};

// What the bench accumulates over the steps of one scenario.
struct Scores {
  std::vector<double> feed_ms, octomap_ms;
  std::array<std::array<double, kLabels>, kLabels> confusion{};  // [truth][predicted]
  std::array<double, kLabels> near_ok{};  // predicted L, truth not L, a true L within tolerance
  double human_prec_sum = 0.0;
  int human_prec_frames = 0, seen_free_max = 0, seen_robot_max = 0, updates = 0;
  std::size_t tp = 0, fp = 0, fn = 0;
  std::map<int, PersonTrack> persons;
};

// One simulation step's bundles and what perception made of them.
struct FedStep {
  std::vector<ilot::sensors::SensorBundle> bundles;
  std::optional<ilot::perception::GridUpdate> last;  // the step's last grid update
  std::int64_t last_stamp_ns = -1;
  std::vector<const ilot::sensors::SensorFrame*> depth_frames;  // into `bundles`
};

absl::StatusOr<std::unique_ptr<ScenarioRun>> LoadRun(const std::string& name) {
  auto scenario = ilot::scenario::Scenario::Load("scenarios/" + name + ".yaml");
  if (!scenario.ok()) return scenario.status();
  auto run = std::make_unique<ScenarioRun>();
  run->name = name;
  run->scenario = *std::move(scenario);
  auto sim = ilot::scenario::CellSimulator::Create(run->scenario);
  auto rig = ilot::scenario::PerceptionRig::Create(run->scenario);
  if (!sim.ok() || !rig.ok()) {
    return absl::InternalError(absl::StrCat(sim.status().ToString(), " ", rig.status().ToString()));
  }
  run->sim = *std::move(sim);
  run->rig = *std::move(rig);
  run->X_W0 = run->rig->X_W0();
  run->X_0W = run->rig->X_0W();
  for (std::size_t s = 0; s < run->scenario.sensors.size(); ++s) {
    const auto& spec_s = run->scenario.sensors[s];
    run->max_rate = std::max(run->max_rate, spec_s.rate_hz);
    if (spec_s.kind == SensorKind::kTof) {
      run->truth_cams.emplace_back(spec_s.tof);
      ++run->n_tof;
    }
    run->n_rgb += spec_s.kind == SensorKind::kRgb;
    run->n_lidar += spec_s.kind == SensorKind::kLidar;
  }
  const ilot::grid::WorkspaceGrid& spec = run->spec();
  run->box_lo = spec.origin_0;
  run->box_hi =
      run->box_lo + spec.cell_m * Eigen::Vector3d(spec.dims[0], spec.dims[1], spec.dims[2]);
  return run;
}

// Steps the simulator to the next frame time exactly (the simulator's due times are rounded to
// ns, so the truth at now is the truth of the frames just fused) and feeds every bundle.
absl::Status StepAndFeed(ScenarioRun& run, int step, Scores& scores, FedStep* out) {
  const std::int64_t target_ns = std::llround(static_cast<double>(step + 1) * 1e9 / run.max_rate);
  out->bundles = run.sim->Step(static_cast<double>(target_ns - run.sim->now_ns()) * 1e-9);
  for (const auto& b : out->bundles) {
    const auto t0 = Clock::now();
    auto up = run.rig->Feed(b);
    if (!up.ok()) return up.status();
    if (!up->has_value()) continue;
    scores.feed_ms.push_back(Ms(Clock::now() - t0));
    out->last = **up;
    out->last_stamp_ns = b.stamp_ns;
    ++scores.updates;
    for (const auto& f : b.frames) {
      if (f.kind == SensorKind::kTof) out->depth_frames.push_back(&f);
    }
  }
  return absl::OkStatus();
}

// OctoMap insertPointCloud of the depth frames (points bounded to the grid box, frame 0);
// returns the milliseconds spent in OctoMap.
double OctomapInsert(const ScenarioRun& run,
                     const std::vector<const ilot::sensors::SensorFrame*>& depth_frames,
                     octomap::OcTree& octree) {
  double ms = 0.0;
  for (const auto* f : depth_frames) {
    const auto& cfg = run.scenario.sensors[static_cast<std::size_t>(f->sensor)].tof;
    octomap::Pointcloud cloud;
    for (int v = 0; v < cfg.K.height; ++v) {
      for (int u = 0; u < cfg.K.width; ++u) {
        const double z = f->depth.at(u, v);
        if (!(z > 0)) continue;
        const Eigen::Vector3d p_W = cfg.X_WC * Eigen::Vector3d((u - cfg.K.cu) / cfg.K.fx * z,
                                                               (v - cfg.K.cv) / cfg.K.fy * z, z);
        const Eigen::Vector3d p0 = run.X_0W * p_W;
        if ((p0.array() < run.box_lo.array()).any() || (p0.array() >= run.box_hi.array()).any())
          continue;
        cloud.push_back(static_cast<float>(p0.x()), static_cast<float>(p0.y()),
                        static_cast<float>(p0.z()));
      }
    }
    const Eigen::Vector3d o = run.X_0W * cfg.X_WC.translation();
    const auto t0 = Clock::now();
    octree.insertPointCloud(cloud,
                            octomap::point3d(static_cast<float>(o.x()), static_cast<float>(o.y()),
                                             static_cast<float>(o.z())));
    ms += Ms(Clock::now() - t0);
  }
  return ms;
}

// Ground truth of the cells the ToF cameras see in `scene`: the noise-free end cell of a ray
// gets the label of the primitive it hits (a person first), the cells every 4th ray crosses
// before it (up to 2 cells short) are free; 0xff marks unseen cells.
void RenderSeenTruth(const ScenarioRun& run, const ilot::sim::Scene& scene,
                     std::vector<std::uint8_t>& truth) {
  const ilot::grid::WorkspaceGrid& spec = run.spec();
  std::fill(truth.begin(), truth.end(), 0xff);
  for (const auto& cam : run.truth_cams) {
    ilot::sim::DepthImage depth;
    std::vector<int> prim;
    cam.RenderTruth(scene, &depth, &prim);
    const auto& cfg = cam.config();
    for (int v = 0; v < cfg.K.height; v += 2) {
      for (int u = 0; u < cfg.K.width; u += 2) {
        const int pi = prim[static_cast<std::size_t>(v) * cfg.K.width + u];
        const double z = depth.at(u, v);
        if (pi < 0 || !(z > 0)) continue;
        const Eigen::Vector3d ray((u - cfg.K.cu) / cfg.K.fx, (v - cfg.K.cv) / cfg.K.fy, 1.0);
        const Eigen::Vector3d o0 = run.X_0W * cfg.X_WC.translation();
        const Eigen::Vector3d end0 = run.X_0W * (cfg.X_WC * (z * ray));
        const CellLabel l = FromSim(scene.primitives()[static_cast<std::size_t>(pi)].label);
        if (auto c = spec.CellOf(end0)) {
          if (truth[*c] == 0xff || Rank(l) > Rank(static_cast<CellLabel>(truth[*c]))) {
            truth[*c] = static_cast<std::uint8_t>(l);
          }
        }
        if (u % 4 != 0 || v % 4 != 0) continue;  // free space: every 4th ray
        const double len = (end0 - o0).norm(), stop = len - 2.0 * spec.cell_m;
        for (double t = 0.2; t < stop; t += 0.5 * spec.cell_m) {
          if (auto c = spec.CellOf(o0 + (end0 - o0) * (t / len)); c && truth[*c] == 0xff) {
            truth[*c] = static_cast<std::uint8_t>(CellLabel::kFree);
          }
        }
      }
    }
  }
}

// Adds the seen cells to the confusion matrix (a predicted cell counts as right when a true
// primitive of its label is within the inflation perception applies on purpose) and tracks the
// seen human cells predicted free. Returns the seen cells that are truly human.
std::vector<std::uint32_t> ScoreSeenCells(const ScenarioRun& run, const ilot::sim::Scene& scene,
                                          const std::vector<std::uint8_t>& truth, Scores& scores) {
  const ilot::grid::WorkspaceGrid& spec = run.spec();
  const ilot::perception::GridParams& params = run.grid().params();
  std::vector<std::uint32_t> seen_human;
  int seen_free = 0, seen_robot = 0;
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    if (truth[c] == 0xff) continue;
    const int pred = static_cast<int>(run.grid().label(c));
    scores.confusion[truth[c]][static_cast<std::size_t>(pred)] += 1.0;
    if (pred != truth[c] && pred >= static_cast<int>(CellLabel::kRobot)) {
      const double tol = pred == static_cast<int>(CellLabel::kRobot)
                             ? params.robot_margin_m + spec.cell_m
                         : pred == static_cast<int>(CellLabel::kBackground) ? 2.6 * spec.cell_m
                                                                            : 2.0 * spec.cell_m;
      const ilot::sim::Label sl =
          pred == static_cast<int>(CellLabel::kRobot)        ? ilot::sim::Label::kRobot
          : pred == static_cast<int>(CellLabel::kBackground) ? ilot::sim::Label::kBackground
          : pred == static_cast<int>(CellLabel::kHuman)      ? ilot::sim::Label::kHuman
                                                             : ilot::sim::Label::kObstacle;
      if (scene.FindContaining(run.X_W0 * spec.Center(c), sl, tol) >= 0)
        scores.near_ok[static_cast<std::size_t>(pred)] += 1.0;
    }
    if (truth[c] == static_cast<std::uint8_t>(CellLabel::kHuman)) {
      seen_human.push_back(c);
      seen_free += pred == static_cast<int>(CellLabel::kFree);
      seen_robot += pred == static_cast<int>(CellLabel::kRobot);
    }
  }
  scores.seen_free_max = std::max(scores.seen_free_max, seen_free);
  scores.seen_robot_max = std::max(scores.seen_robot_max, seen_robot);
  return seen_human;
}

// Human precision against the bodies: the share of all human-labelled cells within 2 cells of a
// true body.
void ScoreHumanPrecision(const ScenarioRun& run, const ilot::sim::Scene& scene, Scores& scores) {
  const ilot::grid::WorkspaceGrid& spec = run.spec();
  std::size_t labelled = 0, on_body = 0;
  for (std::uint32_t c = 0; c < spec.Cells(); ++c) {
    if (run.grid().label(c) != CellLabel::kHuman) continue;
    ++labelled;
    on_body += scene.FindContaining(run.X_W0 * spec.Center(c), ilot::sim::Label::kHuman,
                                    2 * spec.cell_m) >= 0;
  }
  if (labelled > 0) {
    scores.human_prec_sum += static_cast<double>(on_body) / static_cast<double>(labelled);
    ++scores.human_prec_frames;
  }
}

// Entry and labelling times of one true person: the seen human cells on their body (within a
// cell of a capsule) and how many of them are labelled human.
void ScoreLabelling(const ScenarioRun& run, const ilot::scenario::PersonTruth& p,
                    const std::vector<std::uint32_t>& seen_human, PersonTrack& track) {
  const ilot::grid::WorkspaceGrid& spec = run.spec();
  std::size_t mine = 0, mine_human = 0;
  for (std::uint32_t c : seen_human) {
    const Eigen::Vector3d q = run.X_W0 * spec.Center(c);
    bool on = false;
    for (const auto& cap : p.capsules_W) {
      const Eigen::Vector3d ab = cap.b_W - cap.a_W;
      const double s2 = ab.squaredNorm();
      const double t = s2 > 0 ? std::clamp((q - cap.a_W).dot(ab) / s2, 0.0, 1.0) : 0.0;
      on = on || (q - cap.a_W - t * ab).norm() <= cap.radius_m + spec.cell_m;
    }
    if (!on) continue;
    ++mine;
    mine_human += run.grid().label(c) == CellLabel::kHuman;
  }
  const double now = run.sim->now_s();
  if (mine >= 30 && track.entry_s < 0) track.entry_s = now;
  if (track.entry_s >= 0 && track.labelled_s < 0 && 2 * mine_human >= mine && mine >= 30)
    track.labelled_s = now;
}

// People: greedy matching of the true people inside the grid footprint to the tracks (within
// 0.5 m), id switches, labelling times, and unmatched tracks inside the footprint as false (a
// track of a person just outside the grid, seen by the LiDAR, is not).
void ScorePeople(const ScenarioRun& run, const ilot::perception::GridUpdate& last,
                 const std::vector<std::uint32_t>& seen_human, Scores& scores) {
  const ilot::scenario::GroundTruth gt = run.sim->Truth();
  std::vector<bool> used(last.people.size(), false);
  for (const auto& p : gt.people) {
    const Eigen::Vector3d p0 =
        run.X_0W * Eigen::Vector3d(p.pose.position_W.x(), p.pose.position_W.y(), 0.0);
    if (!run.InFootprint(p0.x(), p0.y())) continue;
    int best = -1;
    double best_d = 0.5;
    for (std::size_t k = 0; k < last.people.size(); ++k) {
      const double d = (last.people[k].position_W - p0.head<2>()).norm();
      if (!used[k] && d < best_d) best_d = d, best = static_cast<int>(k);
    }
    PersonTrack& track = scores.persons[p.person];
    if (best >= 0) {
      used[static_cast<std::size_t>(best)] = true;
      ++scores.tp;
      const int id = last.people[static_cast<std::size_t>(best)].id;
      if (track.last_id >= 0 && id != track.last_id) ++track.switches;
      track.last_id = id;
    } else {
      ++scores.fn;
    }
    ScoreLabelling(run, p, seen_human, track);
  }
  for (std::size_t k = 0; k < used.size(); ++k) {
    if (used[k]) continue;
    const Eigen::Vector2d t = last.people[k].position_W;
    bool near_truth = false;
    for (const auto& p : gt.people) {
      const Eigen::Vector3d p0 =
          run.X_0W * Eigen::Vector3d(p.pose.position_W.x(), p.pose.position_W.y(), 0.0);
      near_truth = near_truth || (p0.head<2>() - t).norm() < 0.5;
    }
    scores.fp += run.InFootprint(t.x(), t.y()) && !near_truth ? 1 : 0;
  }
}

// Scores the grid at now against the ground truth (every update of this step is at now: dt =
// 1 / max rate).
void EvaluateNow(const ScenarioRun& run, const ilot::perception::GridUpdate& last,
                 std::vector<std::uint8_t>& truth, Scores& scores) {
  const ilot::sim::Scene scene = run.sim->SceneNow();
  RenderSeenTruth(run, scene, truth);
  const std::vector<std::uint32_t> seen_human = ScoreSeenCells(run, scene, truth, scores);
  ScoreHumanPrecision(run, scene, scores);
  ScorePeople(run, last, seen_human, scores);
}

// The per-label scores as JSON. recall_L over seen cells truly L; precision_L over seen cells
// predicted L, counting those within the label's designed inflation of a true L primitive as
// right; shares: where the seen cells of each true label went.
std::string LabelsJson(const Scores& scores) {
  const auto& confusion = scores.confusion;
  const char* names[kLabels] = {"unknown", "free", "robot", "background", "human", "obstacle"};
  std::string labels = "{";
  for (int l = 1; l < kLabels; ++l) {
    const auto L = static_cast<std::size_t>(l);
    double truly = 0, predicted = 0;
    for (std::size_t k = 0; k < kLabels; ++k) {
      truly += confusion[L][k];
      predicted += confusion[k][L];
    }
    const double hit = confusion[L][L];
    std::string shares;
    for (std::size_t k = 0; k < kLabels; ++k) {
      if (truly > 0 && confusion[L][k] > 0) {
        absl::StrAppend(&shares, shares.empty() ? "" : ",",
                        absl::StrFormat("\"%s\":%.3f", names[k], confusion[L][k] / truly));
      }
    }
    absl::StrAppend(
        &labels, l > 1 ? "," : "",
        absl::StrFormat(
            "\"%s\":{\"precision\":%s,\"recall\":%s,\"seen\":%.0f,\"seen_as\":{%s}}", names[l],
            predicted > 0 ? absl::StrFormat("%.3f", (hit + scores.near_ok[L]) / predicted) : "null",
            truly > 0 ? absl::StrFormat("%.3f", hit / truly) : "null", truly, shares));
  }
  labels += "}";
  return labels;
}

// The scenario's JSON line on stdout.
void PrintReport(const ScenarioRun& run, const Scores& scores, double sim_s) {
  const auto& confusion = scores.confusion;
  const std::size_t tp = scores.tp, fp = scores.fp, fn = scores.fn;
  int switches = 0, labelled_people = 0;
  double to_label_ms = 0.0;
  for (const auto& [id, t] : scores.persons) {
    switches += t.switches;
    if (t.labelled_s >= 0) {
      to_label_ms += 1e3 * (t.labelled_s - t.entry_s);
      ++labelled_people;
    }
  }
  const double human_truly = [&] {
    double s = 0;
    for (int k = 0; k < kLabels; ++k) s += confusion[4][static_cast<std::size_t>(k)];
    return s;
  }();
  auto share_of_human = [&](CellLabel l) {
    return human_truly > 0
               ? absl::StrFormat("%.4f", confusion[4][static_cast<std::size_t>(l)] / human_truly)
               : std::string("null");
  };
  absl::PrintF(
      "{\"bench\":\"scenarios\",\"scenario\":\"%s\",\"cells\":%zu,\"sensors\":\"%d ToF + %d RGB + "
      "%d LiDAR\","
      "\"sim_s\":%.1f,\"frames\":%zu,\"ms_per_frame\":%.3f,\"ms_p90\":%.3f,\"octomap_ms_per_"
      "frame\":%s,"
      "\"labels\":%s,\"human_recall\":%s,\"human_precision\":%s,\"seen_human_cells_free_max\":%d,"
      "\"seen_human_cells_robot_max\":%d,"
      "\"seen_human_as_robot_share\":%s,\"seen_human_as_free_share\":%s,"
      "\"seen_human_as_background_share\":%s,"
      "\"detection\":{\"precision\":%s,\"recall\":%s,\"matched\":%zu},\"id_switches\":%d,"
      "\"people\":%zu,\"time_to_label_ms\":%s}\n",
      run.name, run.spec().Cells(), run.n_tof, run.n_rgb, run.n_lidar, sim_s, scores.feed_ms.size(),
      Percentile(scores.feed_ms, 0.5), Percentile(scores.feed_ms, 0.9),
      scores.octomap_ms.empty() ? "null"
                                : absl::StrFormat("%.1f", Percentile(scores.octomap_ms, 0.5)),
      LabelsJson(scores),
      human_truly > 0 ? absl::StrFormat("%.3f", confusion[4][4] / human_truly) : "null",
      scores.human_prec_frames
          ? absl::StrFormat("%.3f", scores.human_prec_sum / scores.human_prec_frames)
          : "null",
      scores.seen_free_max, scores.seen_robot_max, share_of_human(CellLabel::kRobot),
      share_of_human(CellLabel::kFree), share_of_human(CellLabel::kBackground),
      tp + fp ? absl::StrFormat("%.3f", static_cast<double>(tp) / static_cast<double>(tp + fp))
              : "null",
      tp + fn ? absl::StrFormat("%.3f", static_cast<double>(tp) / static_cast<double>(tp + fn))
              : "null",
      tp, switches, scores.persons.size(),
      labelled_people ? absl::StrFormat("%.0f", to_label_ms / labelled_people) : "null");
  std::fflush(stdout);
}

int RunOne(const std::string& name, bool quick, const std::string& out_dir) {
  auto run = LoadRun(name);
  if (!run.ok()) {
    std::fprintf(stderr, "scenarios bench: %s\n", run.status().ToString().c_str());
    return 1;
  }
  const ilot::grid::WorkspaceGrid& spec = (*run)->spec();
  const double sim_s = quick ? 4.0 : 12.0, dt = 1.0 / (*run)->max_rate;
  const int eval_every = quick ? 3 : 2;
  octomap::OcTree octree(spec.cell_m);
  Scores scores;
  std::vector<std::uint8_t> truth(spec.Cells());
  const int steps = static_cast<int>(sim_s / dt + 0.5);
  for (int step = 0; step < steps; ++step) {
    FedStep fed;
    if (auto st = StepAndFeed(**run, step, scores, &fed); !st.ok()) {
      std::fprintf(stderr, "scenarios bench: %s\n", st.ToString().c_str());
      return 1;
    }
    // OctoMap on the same depth frames, every 20th update.
    if (!fed.depth_frames.empty() && scores.updates % 20 == 0) {
      scores.octomap_ms.push_back(OctomapInsert(**run, fed.depth_frames, octree));
    }
    if (!fed.last || step % eval_every != 0 || fed.last_stamp_ns != (*run)->sim->now_ns()) continue;
    EvaluateNow(**run, *fed.last, truth, scores);
  }
  std::filesystem::create_directories(out_dir);
  (void)ilot::perception::WritePng(ilot::perception::RenderTopView((*run)->grid(), 4),
                                   out_dir + "/" + name + "_top.png");
  PrintReport(**run, scores, sim_s);
  return 0;
}

int RunScenariosBench(const ilot::cli::Args& args) {
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const std::string out = ilot::cli::FlagOr(args, "--out", "out/bench/scenarios");
  const std::string only = ilot::cli::FlagOr(args, "--scenario", "");
  int rc = 0;
  for (const char* s : {"scara-table", "baxter-table", "cooking-island"}) {
    if (only.empty() || only == s) rc |= RunOne(s, quick, out);
  }
  return rc;
}

const ilot::cli::Registrar kReg{
    "scenarios", "perception quality and speed on every shipped scenario (sim ground truth)",
    &RunScenariosBench};

}  // namespace
