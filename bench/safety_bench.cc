// `ilot-bench safety [--quick] [--scenario NAME] [--sim-hours H] [--seed N]
//                    [--command-latency-ms MS] [--verbose]`:
// a soak of the whole closed loop in one process on simulated time (issue 11), deterministic from
// the seed, on every shipped scenario (scenarios/*.yaml). One JSON line per scenario. --quick:
// 12 simulated seconds per scenario (one fault of each kind); default 1 simulated hour. --verbose:
// decisions, failed replans and the robot program's progress on stderr.
//
// The loop, every control tick (10 ms of simulated time):
//   CellSimulator::Step -> bundles (joint states at 100 Hz, sensor frames when due)
//   -> PerceptionRig::Feed (the robot-centred semantic grid, tracked people)
//   -> cspace::CSpaceProjection on the robot's LUT -> replan::Replanner::Update (at most one
//      C-space update per tick) -> Replan from the current joint state to the current goal when
//      the running trajectory is done or its remaining path crosses a C-obstacle of the new
//      C-space (every trajectory starts from rest: replanning at every 30 Hz update would keep
//      the robot in its first segment)
//   -> risk::SafetyMonitor (OnJoints, OnGrid, OnPeople, OnPlan, OnInput for "cspace" and each
//      "sensor:<name>") -> Tick -> Decision
//   -> after the command latency (default 10 ms): SetSpeedOverride / SetProtectiveStop on the
//      simulator. New trajectories go to the simulator at once (SetTrajectory: the planning
//      joints through RobotModel::FullConfig, the other joints held where they are).
// The C-space the planner gets: the scenario's static solids (background and obstacles, the
// cells whose centre is inside them: the cell's known map) plus perception's human cells.
// Unknown cells and perception's inflated background are not C-obstacles here: on the shipped
// scenarios they cover the whole C-space of every robot (unknown: all the cameras do not see;
// background: grazing-angle thickening around the arm's mount), so nothing could move; perceived
// obstacle cells neither: the robot's own surface cells just outside perception's robot margin
// put the current configuration in collision. Cells whose C-obstacle is the whole C-space (the
// robot's fixed base and what touches it) count as free. The monitor gets perception's grid and
// people unchanged: the safety side is the product's.
// Goals: each cycle station's nearest C-cell clear of the static solids by the skeleton margin
// + 1 (stations where the tool touches a table are C-obstacles on the conservative LUT); the
// robot starts at the first. The skeleton margin: the largest of 2 (the thesis), 1.5, 1, 0.5
// C-cells with which every move of the cycle plans in the static cell (`skeleton_delta`).
// Perception, projection and planning take no simulated time; the reaction time the SSM uses is
//   T_r = longest frame period of the fusing sensors (data age) + control tick + command latency.
// The monitor's clock is a util::SimulatedClock set to the simulator's time. Inputs, deadlines
// and zones: scenario::SafetySetup, as the service builds them (sensors at three periods of their
// rate, grid/people/cspace/trajectory at three of the slowest fusing sensor's, joints at the
// scenario's safety.joint_deadline_ms; the current trajectory is re-sent with every C-space
// update).
// A cycle is one completed station-to-station move (the robot's C-cell is the goal's and the
// trajectory is done), then the cycle's dwell, then the next station.
//
// People: the scenario's people are replaced by randomised ones (scenario::RandomPeople: 2-3
// people, walks up to 1.6 m/s, sudden approaches, reaching over the table, standing in the
// robot's path, wandering, entering the robot-only zone). Faults, from the seed (one of each kind
// first, then random kinds; one every 30-90 s, 2.5-3 s in a quick run): a sensor silent for
// 0.5 s (its frames are dropped before the rig), a frozen C-space for 1 s (no projection, no
// replan, no "cspace" input), stale joint states for 0.5 s (no OnJoints).
//
// Fields (ground truth = CellSimulator::Truth(), the true bodies; "moving" = not protectively
// stopped and some joint velocity > 1e-6):
//   cycles, cycles_per_hour         completed station-to-station moves
//   contacts_while_moving           control ticks with a moving robot body (frame > 0) touching
//                                   a true body while moving (contacts_any_part: any robot
//                                   body, truth.contact, the fixed base included)
//   min_separation_m                smallest true distance between the moving bodies and the
//                                   people while moving (min_separation_any_part_m: any body)
//   margin_m                        C + Z_d + Z_r, the SSM's constant terms: the separation left
//                                   when a stop ends; margin_held = min_separation_m >= margin_m
//   stops, stops_by_reason          rising edges of the monitor's stop, by reason
//   unnecessary_stops               stops whose cause is not real by ground truth:
//                                   separation:* when the true distance d has SSM margin
//                                   SeparationMargin(d, v_h = 1.6 m/s) > 4 grid cells (the
//                                   conservatism built in: perception's human cells reach up to
//                                   2 cells past the body, the field's bound about 2 more);
//                                   zone:* when nobody was in a robot-only zone in the last 1 s;
//                                   stale:* when no fault was active (or ended within 1 s)
//   reduced_speed_share             share of in-transit ticks (a goal not reached yet, outside
//                                   the dwell) with the applied override < 1 and no stop;
//                                   stopped_share: in-transit ticks under a protective stop
//   stop_latency_p99_ms / _max_ms   over every robot-only-zone entry (truth rising edge) and
//                                   every fault: time until the simulator's protective stop is
//                                   engaged (0 if it already was)
//   zone_*                          entries, the ones that left before a stop (missed), the worst
//                                   latency and its target one frame period + 33 ms
//   faults_*                        per fault the latency from the fault's start (the data
//                                   stamped after it are dropped) to the simulator's stop;
//                                   within deadline: <= the input's deadline + control tick +
//                                   command latency; detected: the monitor gave a stale:* reason
//   targets                         the issue's: contacts 0, margin held, zone stops within a
//                                   frame + 33 ms (none missed), faults within their deadline,
//                                   cycles_per_hour >= 1.5 x the baseline's
//   baseline_cycles_per_hour        the same people scripts and seed without this product: the
//                                   scenario's fixed cycle (move_s, dwell_s), a monitored stop
//                                   while anybody's true floor position is in a collaborative
//                                   or robot-only zone, resumed 1 s after it is clear (truth
//                                   only, like a safety laser scanner; no sensors rendered)
//   baseline_same_speed_*           the same baseline with the cycle's move_s = free_move_s, the
//                                   mean over goals of this run's fastest move to each (the
//                                   replanner's motions are not the programmed move_s): the
//                                   gain of SSM over zone stops at equal robot speed
//   wall_s                          wall time of the scenario (all runs)
// LUTs: out/luts/<robot>.lut when the scenario's grid is the robot's reference grid, else
// out/luts/<robot>-<scenario>.lut; built (2 threads) and cached when missing or stale.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/cspace/cspace_projection.h"
#include "ilot/lut/lut_file.h"
#include "ilot/maps/cspace_maps.h"
#include "ilot/replan/replanner.h"
#include "ilot/risk/safety_monitor.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/scenario/people_scripts.h"
#include "ilot/scenario/perception_rig.h"
#include "ilot/scenario/safety_setup.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"
#include "scenario_lut.h"

namespace {

using ilot::scenario::CellSimulator;
using ilot::scenario::GroundTruth;
using ilot::scenario::Scenario;
using ilot::sensors::SensorKind;
namespace risk = ilot::risk;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int64_t kTickNs = 10'000'000;  // control tick

double Pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())) - 1));
  return v[i];
}

std::string Num(double v, int digits = 3) {
  return std::isfinite(v) ? absl::StrFormat("%.*f", digits, v) : std::string("null");
}

std::string MapJson(const std::map<std::string, int>& m) {
  std::string s = "{";
  for (const auto& [k, v] : m) absl::StrAppend(&s, s.size() > 1 ? "," : "", "\"", k, "\":", v);
  return s + "}";
}

struct Options {
  double sim_s = 3600;
  uint64_t seed = 1;
  bool quick = false;
  int64_t latency_ns = 10'000'000;
  bool verbose = false;  ///< events on stderr
};

// True surface distance between the robot's moving bodies (frame > 0; the fixed base cannot
// hit anybody) and the people's capsules, +inf without people.
double MovingPartsDistance(const Scenario& sc, std::span<const double> q, const GroundTruth& gt) {
  if (gt.people.empty()) return kInf;
  const std::vector<Eigen::Isometry3d> X = sc.robot.Forward(q);
  double d = kInf;
  for (const ilot::robot::Body& b : sc.robot.bodies()) {
    if (b.envelope || b.frame == 0) continue;
    for (const ilot::robot::Shape& shape : b.shapes) {
      const ilot::robot::Shape s_W = shape.Transformed(sc.X_W_R * X[static_cast<size_t>(b.frame)]);
      for (const auto& p : gt.people) {
        for (const auto& c : p.capsules_W)
          d = std::min(d, ilot::scenario::ShapeCapsuleDistance(s_W, c));
      }
    }
  }
  return d;
}

// Workspace cells whose C-obstacle is the whole C-space: the robot touches them in every
// configuration (its fixed base, or background drawn around the arm's mount, e.g. Baxter's torso
// and the SCARA's table under its column, inflated by perception's background margin). As
// obstacles they would block every plan; they are part of the robot's own volume and count as
// free, like the moving links' volumes perception labels robot.
std::vector<uint8_t> WholeCSpaceCells(ilot::cspace::RunSource& lut) {
  const ilot::grid::WorkspaceGrid& g = lut.grid();
  std::vector<uint8_t> out(static_cast<size_t>(g.Cells()), 0);
  for (int64_t c = 0; c < g.Cells(); ++c) {
    uint64_t covered = 0;
    (void)lut.ForEachRun(c, [&](auto, auto length) { covered += static_cast<uint64_t>(length); });
    out[static_cast<size_t>(c)] = covered >= lut.CSpaceCells() ? 1 : 0;
  }
  return out;
}

// The scenario's LUT (cached in out/luts/).
absl::StatusOr<ilot::cspace::CSpaceProjection> OpenProjection(const Scenario& sc,
                                                              std::vector<uint8_t>* whole) {
  auto src = bench::OpenOrBuildScenarioLut(sc, "safety bench");
  if (!src.ok()) return src.status();
  auto source = std::make_shared<ilot::cspace::RunSource>(*std::move(src));
  *whole = WholeCSpaceCells(*source);
  return ilot::cspace::CSpaceProjection::Create(std::move(source));
}

enum class FaultKind { kSensor, kCSpace, kJoints };

struct Fault {
  FaultKind kind = FaultKind::kSensor;
  int64_t start_ns = 0, end_ns = 0;
  int sensor = -1;          // kSensor
  std::string input;        // the monitor input it starves
  int64_t target_ns = 0;    // deadline + tick + command latency
  int64_t stopped_ns = -1;  // first time the simulator was stopped, from start_ns
  bool detected = false;    // the monitor reported a stale:* reason during it
};

std::vector<Fault> MakeFaults(const Scenario& sc, const Options& o, std::mt19937_64& rng) {
  std::vector<Fault> out;
  const bool quick = o.quick;
  double t = quick ? 3.0 : 20.0;
  std::uniform_real_distribution<double> gap(quick ? 2.5 : 30.0, quick ? 3.0 : 90.0);
  std::uniform_int_distribution<int> pick_kind(0, 2);
  std::uniform_int_distribution<int> pick_sensor(
      0, std::max(0, static_cast<int>(sc.sensors.size()) - 1));
  for (int k = 0; t < o.sim_s - 2.0; ++k) {
    Fault f;
    f.kind = static_cast<FaultKind>(k < 3 ? k : pick_kind(rng));
    if (f.kind == FaultKind::kSensor && sc.sensors.empty()) f.kind = FaultKind::kJoints;
    const double dur = f.kind == FaultKind::kCSpace ? 1.0 : 0.5;
    f.start_ns = std::llround(t * 1e9);
    f.end_ns = f.start_ns + std::llround(dur * 1e9);
    if (f.kind == FaultKind::kSensor) f.sensor = pick_sensor(rng);
    out.push_back(f);
    t += dur + gap(rng);
  }
  return out;
}

const char* FaultName(FaultKind k) {
  switch (k) {
    case FaultKind::kSensor:
      return "sensor_silent";
    case FaultKind::kCSpace:
      return "cspace_frozen";
    case FaultKind::kJoints:
      return "joints_stale";
  }
  return "?";
}

struct Report {
  int cycles = 0, contacts = 0, stops = 0, unnecessary = 0;
  double min_sep = kInf, min_sep_any = kInf;  // moving parts / any robot part
  int contacts_any = 0;
  std::map<std::string, int> stops_by_reason;
  int64_t transit_ticks = 0, reduced_ticks = 0, stopped_ticks = 0;
  std::vector<double> latencies_ms;
  int zone_entries = 0, zone_missed = 0;
  double zone_latency_max_ms = 0;
  int replans = 0, replan_failures = 0, rejected = 0;
};

/// The scenario's people replaced by the soak's randomised ones.
Scenario WithSoakPeople(Scenario sc, const Options& o, std::map<std::string, int>* episodes) {
  ilot::scenario::SoakPeopleOptions po;
  po.duration_s = o.sim_s;
  if (o.quick) po.idle_min_s = 2.0, po.idle_max_s = 8.0;
  ilot::scenario::SoakPeople p = ilot::scenario::RandomPeople(sc, o.seed, po);
  sc.people = std::move(p.people);
  *episodes = std::move(p.episodes);
  return sc;
}

// The cell without this product: the scenario's fixed cycle, a monitored stop while anybody is
// in a collaborative or robot-only zone (truth), resumed 1 s after it is clear.
struct Baseline {
  int cycles = 0, contacts = 0;
};

absl::StatusOr<Baseline> RunBaseline(Scenario sc, const Options& o) {
  sc.sensors.clear();  // the baseline uses the truth, like a safety laser scanner
  auto sim = CellSimulator::Create(sc, {.joint_rate_hz = 100.0, .run_cycle = true});
  if (!sim.ok()) return sim.status();
  Baseline b;
  const auto& stations = sc.cycle->stations;
  size_t next = 1 % stations.size();
  int64_t clear_since = 0;
  bool stopped = false;
  const int64_t end_ns = std::llround(o.sim_s * 1e9);
  while ((*sim)->now_ns() < end_ns) {
    (*sim)->Step(static_cast<double>(kTickNs) * 1e-9);
    const GroundTruth gt = (*sim)->Truth();
    bool inside = false;
    for (const auto& p : gt.people) {
      inside = inside || (p.zone >= 0 && sc.zones[static_cast<size_t>(p.zone)].kind !=
                                             ilot::scenario::ZoneKind::kHumanOnly);
    }
    const int64_t now = (*sim)->now_ns();
    if (inside) {
      stopped = true;
      clear_since = -1;
    } else if (stopped) {
      if (clear_since < 0) clear_since = now;
      if (now - clear_since >= 1'000'000'000) stopped = false;
    }
    (*sim)->SetProtectiveStop(stopped);
    const auto& qd = (*sim)->joint_velocities();
    const bool moving =
        !(*sim)->protective_stop() &&
        std::any_of(qd.begin(), qd.end(), [](double v) { return std::abs(v) > 1e-6; });
    b.contacts += moving && gt.contact ? 1 : 0;
    const auto& target = sc.stations[static_cast<size_t>(stations[next])].q;
    const auto& q = (*sim)->joint_positions();
    double err = 0;
    for (size_t j = 0; j < q.size() && j < target.size(); ++j)
      err = std::max(err, std::abs(q[j] - target[j]));
    if (err < 1e-3) {
      ++b.cycles;
      next = (next + 1) % stations.size();
    }
  }
  return b;
}

int RunOne(const std::string& name, const Options& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  auto loaded = Scenario::Load("scenarios/" + name + ".yaml");
  if (!loaded.ok()) {
    std::fprintf(stderr, "safety bench: %s\n", loaded.status().ToString().c_str());
    return 1;
  }
  if (!loaded->cycle || loaded->cycle->stations.size() < 2) {
    std::fprintf(stderr, "safety bench: %s has no robot cycle\n", name.c_str());
    return 1;
  }
  std::map<std::string, int> episodes;
  Scenario sc = WithSoakPeople(*std::move(loaded), o, &episodes);
  const auto& robot = sc.robot;
  auto fail = [&](const absl::Status& st) {
    std::fprintf(stderr, "safety bench: %s: %s\n", name.c_str(), st.ToString().c_str());
    return 1;
  };
  std::vector<uint8_t> fixed_cells;  // WholeCSpaceCells
  auto proj_or = OpenProjection(sc, &fixed_cells);
  if (!proj_or.ok()) return fail(proj_or.status());
  ilot::cspace::CSpaceProjection& proj = *proj_or;
  // The C-space the planner gets: the scenario's static solids (background and obstacles,
  // cells whose centre is inside, the known map of the cell) plus perception's human cells.
  // Unknown cells and perception's inflated background are not C-obstacles here: on the shipped
  // scenarios they cover the whole C-space of every robot (unknown: everything the cameras do
  // not see; background: grazing-angle thickening around the arm's mount), so nothing could
  // move. Perceived obstacle cells are left out as well: the robot's own surface cells just
  // outside perception's robot margin put the current configuration in collision.
  std::vector<uint8_t> static_cells(fixed_cells.size(), 0);
  {
    Scenario solids = sc;
    solids.background.insert(solids.background.end(), sc.obstacles.begin(), sc.obstacles.end());
    for (uint32_t c : ilot::scenario::BackgroundCells(solids, sc.grid, 0.0)) {
      if (!fixed_cells[c]) static_cells[c] = 1;
    }
  }
  std::vector<ilot::cspace::LabelledCell> statics;
  for (uint32_t c = 0; c < static_cast<uint32_t>(static_cells.size()); ++c) {
    if (static_cells[c]) statics.push_back({c, ilot::cspace::Label::kObstacle});
  }
  if (auto st = proj.Rebuild(statics); !st.ok()) return fail(st);
  proj.Publish();
  // The goals: each cycle station's nearest C-cell clear of the static cell by the skeleton
  // margin + 1 C-cell (less where the C-space is too thin; stations where the tool touches a
  // table are C-obstacles on the conservative LUT); the robot starts at the first one. The
  // skeleton margin delta: the largest of 2 (the thesis), 1.5, 1, 0.5 C-cells with which every
  // move of the cycle is plannable in the static cell.
  const int n_plan = robot.planning_dofs();
  const auto& cycle = *sc.cycle;
  std::vector<Eigen::VectorXd> goals;
  std::optional<ilot::replan::Replanner> replanner_opt;
  double skeleton_delta = 2.0;
  for (; skeleton_delta >= 0.5; skeleton_delta -= 0.5) {
    auto rp = ilot::replan::Replanner::Create(robot, {.delta = skeleton_delta, .threads = 2});
    if (!rp.ok()) return fail(rp.status());
    if (auto st = rp->Update(proj.obstacle(), proj.human()); !st.ok()) return fail(st);
    const auto& g0 = rp->maps().grid;
    goals.clear();
    for (int k : cycle.stations) {
      const auto& q = sc.stations[static_cast<size_t>(k)].q;
      Eigen::VectorXd g(n_plan);
      for (int i = 0; i < n_plan; ++i) g[i] = q[static_cast<size_t>(i)];
      int64_t cell = -1;
      for (double min_d = skeleton_delta + 1; cell < 0 && min_d > 0.4; min_d -= 0.5)
        cell = ilot::maps::NearestClearCell(g0, g0.CellAtJoints(g), min_d);
      if (cell < 0) {
        return fail(absl::FailedPreconditionError(absl::StrCat(
            "station ", sc.stations[static_cast<size_t>(k)].name, ": no clear C-cell")));
      }
      goals.push_back(g0.JointsOfCell(cell));
    }
    bool all = true;
    for (size_t k = 0; k < goals.size() && all; ++k) {
      all = rp->Replan(goals[k], goals[(k + 1) % goals.size()]).status ==
            ilot::planning::PlanStatus::kSuccess;
      rp->Reset();
    }
    if (all) break;
  }
  skeleton_delta = std::max(skeleton_delta, 0.5);
  {  // A fresh replanner with the chosen margin (no path memo from the calibration).
    auto rp = ilot::replan::Replanner::Create(robot, {.delta = skeleton_delta, .threads = 2});
    if (!rp.ok()) return fail(rp.status());
    replanner_opt.emplace(*std::move(rp));
  }
  ilot::replan::Replanner& replanner = *replanner_opt;
  const auto& cgrid = replanner.maps().grid;
  for (int i = 0; i < n_plan; ++i) sc.q_initial[static_cast<size_t>(i)] = goals[0][i];
  auto sim_or = CellSimulator::Create(sc, {.joint_rate_hz = 100.0, .run_cycle = false});
  if (!sim_or.ok()) return fail(sim_or.status());
  auto rig_or = ilot::scenario::PerceptionRig::Create(sc);
  if (!rig_or.ok()) return fail(rig_or.status());
  CellSimulator& sim = **sim_or;
  ilot::scenario::PerceptionRig& rig = **rig_or;

  // Rates and the SSM's reaction time.
  double max_period_s = 0;
  for (const auto& s : sc.sensors) {
    if (s.kind == SensorKind::kRgb) continue;
    max_period_s = std::max(max_period_s, 1.0 / s.rate_hz);
  }
  const double tick_s = static_cast<double>(kTickNs) * 1e-9;
  const double latency_s = static_cast<double>(o.latency_ns) * 1e-9;
  // The cell's monitor as the service builds it (zones in frame 0, one watchdog per source),
  // with the reaction time of this loop.
  ilot::scenario::MonitorSetup setup = ilot::scenario::SafetySetup(sc, 100.0);
  risk::MonitorConfig& mc = setup.config;
  mc.ssm.reaction_time_s = max_period_s + tick_s + latency_s;
  const std::vector<risk::InputSpec>& inputs = setup.inputs;
  const Eigen::Isometry3d& X_0W = rig.X_0W();
  ilot::util::SimulatedClock clock(0, 0);
  auto monitor_or = risk::SafetyMonitor::Create(robot, rig.grid().spec(), mc, inputs, clock);
  if (!monitor_or.ok()) return fail(monitor_or.status());
  risk::SafetyMonitor& monitor = **monitor_or;
  const double margin_m =
      mc.ssm.intrusion_m + mc.ssm.human_uncertainty_m + mc.ssm.robot_uncertainty_m;
  const risk::Stopping stopping = risk::Stopping::FromRobot(robot.safety());
  const double tol_m = 4 * sc.grid.cell_m;
  std::vector<int> sensor_input;
  for (const auto& s : sc.sensors) sensor_input.push_back(monitor.input("sensor:" + s.name));
  const int cspace_in = monitor.input("cspace");

  std::mt19937_64 rng(o.seed * 7919 + 17);
  std::vector<Fault> faults = MakeFaults(sc, o, rng);
  for (Fault& f : faults) {
    f.input = f.kind == FaultKind::kJoints ? "joints"
              : f.kind == FaultKind::kCSpace
                  ? "cspace"
                  : "sensor:" + sc.sensors[static_cast<size_t>(f.sensor)].name;
    f.target_ns = monitor.watchdogs().deadline_ns(monitor.input(f.input)) + kTickNs + o.latency_ns;
  }

  // Robot program: from the first goal to the next.
  size_t goal_k = 1;
  Eigen::VectorXd goal = goals[goal_k];
  int64_t move_start_ns = 0;                           // of the current move
  std::vector<double> move_min_s(goals.size(), kInf);  // fastest move to each goal
  int64_t dwell_until = -1;
  auto full = [&](const Eigen::VectorXd& qp) {
    std::vector<double> v(qp.data(), qp.data() + qp.size());
    std::vector<double> f = robot.FullConfig(v);
    const auto& cur = sim.joint_positions();
    for (size_t j = static_cast<size_t>(n_plan); j < f.size(); ++j) f[j] = cur[j];
    return f;
  };
  auto here = [&] {
    const auto& q = sim.joint_positions();
    Eigen::VectorXd h(n_plan);
    for (int i = 0; i < n_plan; ++i) h[i] = q[static_cast<size_t>(i)];
    return h;
  };

  Report r;
  std::deque<std::pair<int64_t, risk::Decision>> pending;  // commands in flight
  // was_stop: the start-up stop (no input arrived yet) is not counted.
  bool have_cspace = false, first_update = true, was_stop = true, was_in_zone = false;
  int64_t zone_entry_ns = -1, last_in_zone_ns = std::numeric_limits<int64_t>::min() / 2;
  int64_t last_fault_end_ns = std::numeric_limits<int64_t>::min() / 2;
  const int64_t end_ns = std::llround(o.sim_s * 1e9);
  std::vector<ilot::cspace::LabelledCell> delta;
  std::optional<risk::PlannedMotion> current;  // the trajectory the simulator runs
  std::vector<Eigen::VectorXd> current_path;   // its planning joints

  while (sim.now_ns() < end_ns) {
    // Commands due now.
    while (!pending.empty() && pending.front().first <= sim.now_ns()) {
      const risk::Decision& d = pending.front().second;
      sim.SetProtectiveStop(d.stop);
      sim.SetSpeedOverride(d.speed_override);
      pending.pop_front();
    }
    // Stop latencies: the simulator's stop state as the commands take effect.
    if (sim.protective_stop()) {
      const int64_t t = sim.now_ns();
      for (Fault& f : faults) {
        if (t >= f.start_ns && f.stopped_ns < 0) f.stopped_ns = t - f.start_ns;
      }
      if (zone_entry_ns >= 0) {
        const double ms = static_cast<double>(t - zone_entry_ns) * 1e-6;
        r.latencies_ms.push_back(ms);
        r.zone_latency_max_ms = std::max(r.zone_latency_max_ms, ms);
        zone_entry_ns = -1;
      }
    }
    std::vector<ilot::sensors::SensorBundle> bundles = sim.Step(tick_s);
    const int64_t now = sim.now_ns();
    clock.SetMonotonicNs(now);
    const Fault* active = nullptr;
    for (const Fault& f : faults) {
      if (now > f.start_ns && now - kTickNs < f.end_ns) active = &f;  // overlaps this step
    }
    // A fault starves its input of the data stamped in (start, end].
    auto starved = [&](FaultKind k, int64_t stamp) {
      return active && active->kind == k && stamp > active->start_ns && stamp <= active->end_ns;
    };
    bool changed = false;
    int64_t update_stamp = 0;
    for (auto& b : bundles) {
      if (b.joints && !starved(FaultKind::kJoints, b.joints->stamp_ns)) {
        const auto& qd = sim.joint_velocities();
        if (auto st = monitor.OnJoints(b.joints->stamp_ns, b.joints->q, qd); !st.ok())
          return fail(st);
      }
      std::erase_if(b.frames, [&](const auto& f) {
        return f.sensor == (active ? active->sensor : -1) &&
               starved(FaultKind::kSensor, f.stamp_ns);
      });
      for (const auto& f : b.frames) {
        if (auto st = monitor.OnInput(sensor_input[static_cast<size_t>(f.sensor)], f.stamp_ns);
            !st.ok())
          return fail(st);
      }
      auto up = rig.Feed(b);
      if (!up.ok()) return fail(up.status());
      if (!up->has_value()) continue;
      const ilot::perception::GridUpdate& u = **up;
      std::vector<uint32_t> cells;
      std::vector<uint8_t> labels;
      for (const auto& c : u.changes) {
        cells.push_back(c.cell);
        labels.push_back(static_cast<uint8_t>(c.label));
      }
      if (auto st = monitor.OnGrid(u.stamp_ns, cells, labels, false); !st.ok()) return fail(st);
      std::vector<risk::TrackedHuman> people;
      for (const auto& p : u.people) people.push_back({p.id, p.position_W, p.velocity_W_mps});
      if (auto st = monitor.OnPeople(u.stamp_ns, std::move(people)); !st.ok()) return fail(st);
      if (starved(FaultKind::kCSpace, u.stamp_ns)) continue;
      // The C-space: the static solids plus perception's human cells (the whole grid the first
      // time, the changes after).
      delta.clear();
      auto dynamic = [](ilot::perception::CellLabel l) {
        return l == ilot::perception::CellLabel::kHuman ? ilot::cspace::Label::kHuman
                                                        : ilot::cspace::Label::kFree;
      };
      if (first_update) {
        const auto& spec = rig.grid().spec();
        for (uint32_t c = 0; c < static_cast<uint32_t>(spec.Cells()); ++c) {
          if (fixed_cells[c]) continue;
          const ilot::cspace::Label l =
              static_cells[c] ? ilot::cspace::Label::kObstacle : dynamic(rig.grid().label(c));
          if (l != ilot::cspace::Label::kFree) delta.push_back({c, l});
        }
        if (auto st = proj.Rebuild(delta); !st.ok()) return fail(st);
        first_update = false;
      } else {
        for (const auto& c : u.changes) {
          if (!fixed_cells[c.cell] && !static_cells[c.cell])
            delta.push_back({c.cell, dynamic(c.label)});
        }
        if (auto st = proj.Apply(delta); !st.ok()) return fail(st);
      }
      changed = true;
      update_stamp = u.stamp_ns;
    }
    if (changed) {
      proj.Publish();
      if (auto st = replanner.Update(proj.obstacle(), proj.human()); !st.ok()) return fail(st);
      have_cspace = true;
      if (auto st = monitor.OnInput(cspace_in, update_stamp); !st.ok()) return fail(st);
      // The planner's output: a replan in transit when the trajectory is done or its remaining
      // path crosses a C-obstacle of the new C-space (every trajectory starts from rest, so a
      // replan at every update would never get the robot out of its first segment at 30 Hz),
      // the current trajectory otherwise, a hold while dwelling.
      if (dwell_until >= 0) {
        current.reset();
      } else {
        bool replan = !current || sim.trajectory_done();
        if (!replan) {
          const Eigen::VectorXd h = here();
          size_t at = 0;
          double best = kInf;
          for (size_t i = 0; i < current_path.size(); ++i) {
            const double dq = (current_path[i] - h).norm();
            if (dq < best) best = dq, at = i;
          }
          for (size_t i = at; i < current_path.size() && !replan; ++i)
            replan = cgrid.occupancy[static_cast<size_t>(cgrid.CellAtJoints(current_path[i]))] != 0;
        }
        if (replan) {
          const ilot::replan::ReplanResult res = replanner.Replan(here(), goal);
          ++r.replans;
          if (res.status != ilot::planning::PlanStatus::kSuccess) {
            ++r.replan_failures;
            if (o.verbose) {
              std::fprintf(stderr, "%.2f replan %s: %s\n", static_cast<double>(now) * 1e-9,
                           std::string(ilot::planning::PlanStatusName(res.status)).c_str(),
                           res.reason.c_str());
            }
          }
          ilot::scenario::JointTrajectory jt;
          risk::PlannedMotion plan;
          current_path.clear();
          for (const auto& w : res.trajectory.waypoints) {
            std::vector<double> q = full(w.q), qd(q.size(), 0.0);
            for (int i = 0; i < w.qdot.size() && i < n_plan; ++i)
              qd[static_cast<size_t>(i)] = w.qdot[i];
            jt.points.push_back({w.t, q});
            plan.q.push_back(std::move(q));
            plan.qdot.push_back(std::move(qd));
            plan.t_s.push_back(w.t);
            current_path.push_back(w.q);
          }
          if (!jt.points.empty() && !sim.SetTrajectory(std::move(jt)).ok()) ++r.rejected;
          if (!plan.q.empty()) current = std::move(plan);
        }
      }
      risk::PlannedMotion plan;
      if (current) {
        plan = *current;
      } else {
        plan.q.push_back(sim.joint_positions());
        plan.qdot.emplace_back(sim.joint_positions().size(), 0.0);
        plan.t_s.push_back(0.0);
      }
      if (auto st = monitor.OnPlan(update_stamp, std::move(plan)); !st.ok()) return fail(st);
    }

    // The monitor decides; the command reaches the simulator after the latency.
    const risk::Decision d = monitor.Tick();
    pending.emplace_back(now + o.latency_ns, d);
    const GroundTruth gt = sim.Truth();
    if (gt.human_in_robot_only_zone) last_in_zone_ns = now;
    if (o.verbose && (d.changed || now % 1'000'000'000 == 0)) {
      std::string pts;
      for (const auto& p : d.points)
        absl::StrAppendFormat(&pts, " %s:sep=%.2f,allow=%.2f,plan=%.2f", p.name, p.separation_m,
                              p.allowed_speed_mps, p.planned_speed_mps);
      std::fprintf(stderr, "%.2f stop=%d reason=%s override=%.2f truth_d=%.2f people=%zu%s\n",
                   static_cast<double>(now) * 1e-9, d.stop, d.reason.c_str(), d.speed_override,
                   gt.min_human_robot_distance_m, gt.people.size(), pts.c_str());
    }
    if (d.stop && !was_stop) {
      ++r.stops;
      const std::string kind = d.reason.substr(0, d.reason.find(':'));
      ++r.stops_by_reason[d.reason];
      bool needless = false;
      if (kind == "separation") {
        needless = risk::SeparationMargin(mc.ssm, stopping, gt.min_human_robot_distance_m,
                                          mc.ssm.default_human_speed_mps) > tol_m;
      } else if (kind == "zone") {
        needless = now - last_in_zone_ns > 1'000'000'000;
      } else if (kind == "stale") {
        needless = !active && now - last_fault_end_ns > 1'000'000'000 && now > 2'000'000'000;
      }
      r.unnecessary += needless ? 1 : 0;
    }
    was_stop = d.stop;
    for (Fault& f : faults) {
      if (now <= f.start_ns) break;
      if (now <= f.end_ns + f.target_ns && d.stop && d.reason.rfind("stale:", 0) == 0)
        f.detected = true;
      if (now > f.end_ns) last_fault_end_ns = std::max(last_fault_end_ns, f.end_ns);
    }
    // Robot-only zone entries.
    if (gt.human_in_robot_only_zone && !was_in_zone) {
      ++r.zone_entries;
      zone_entry_ns = now;
    }
    if (sim.protective_stop() && zone_entry_ns == now) {  // stopped already
      r.latencies_ms.push_back(0.0);
      zone_entry_ns = -1;
    } else if (zone_entry_ns >= 0 && !gt.human_in_robot_only_zone) {
      ++r.zone_missed;
      zone_entry_ns = -1;
    }
    was_in_zone = gt.human_in_robot_only_zone;
    // Motion and separation by ground truth.
    const auto& qd = sim.joint_velocities();
    const bool moving = !sim.protective_stop() && std::any_of(qd.begin(), qd.end(), [](double v) {
      return std::abs(v) > 1e-6;
    });
    if (moving) {
      const double moving_d = MovingPartsDistance(sc, sim.joint_positions(), gt);
      r.min_sep_any = std::min(r.min_sep_any, gt.min_human_robot_distance_m);
      if (o.verbose && moving_d < margin_m) {
        std::string pts;
        for (const auto& p : d.points)
          absl::StrAppendFormat(&pts, " %s:sep=%.2f", p.name, p.separation_m);
        std::fprintf(stderr,
                     "%.2f below margin while moving: truth %.3f override %.2f%s; human cells %d,"
                     " people at",
                     static_cast<double>(now) * 1e-9, moving_d, sim.speed_override(), pts.c_str(),
                     monitor.field().human_cells());
        for (const auto& p : gt.people) {
          const Eigen::Vector3d x0 =
              X_0W * Eigen::Vector3d(p.pose.position_W.x(), p.pose.position_W.y(), 0.0);
          std::fprintf(stderr, " (%.2f %.2f)_0", x0.x(), x0.y());
        }
        std::fprintf(stderr, "\n");
      }
      r.contacts += moving_d <= 0 ? 1 : 0;
      r.contacts_any += gt.contact ? 1 : 0;
      r.min_sep = std::min(r.min_sep, moving_d);
    }
    // The robot program.
    if (o.verbose && now % 1'000'000'000 == 0) {
      std::fprintf(stderr, "%.2f goal %zu here cell %lld goal cell %lld done %d dwell %d\n",
                   static_cast<double>(now) * 1e-9, goal_k,
                   static_cast<long long>(cgrid.CellAtJoints(here())),
                   static_cast<long long>(cgrid.CellAtJoints(goal)), sim.trajectory_done(),
                   dwell_until >= 0);
    }
    if (dwell_until >= 0) {
      if (now >= dwell_until) {
        dwell_until = -1;
        goal_k = (goal_k + 1) % goals.size();
        goal = goals[goal_k];
        move_start_ns = now;
        replanner.Reset();
        current.reset();
      }
    } else if (have_cspace) {
      ++r.transit_ticks;
      if (sim.protective_stop()) {
        ++r.stopped_ticks;
      } else if (sim.speed_override() < 1.0) {
        ++r.reduced_ticks;
      }
      if (sim.trajectory_done() && cgrid.CellAtJoints(here()) == cgrid.CellAtJoints(goal)) {
        ++r.cycles;
        move_min_s[goal_k] =
            std::min(move_min_s[goal_k], static_cast<double>(now - move_start_ns) * 1e-9);
        dwell_until = now + std::llround(cycle.dwell_s * 1e9);
      }
    }
  }
  // Faults: latencies and targets.
  int within = 0, detected = 0;
  std::map<std::string, int> by_kind;
  double fault_max_ms = 0;
  for (const Fault& f : faults) {
    ++by_kind[FaultName(f.kind)];
    const double ms = f.stopped_ns < 0 ? kInf : static_cast<double>(f.stopped_ns) * 1e-6;
    r.latencies_ms.push_back(ms);
    fault_max_ms = std::max(fault_max_ms, ms);
    within += f.stopped_ns >= 0 && f.stopped_ns <= f.target_ns ? 1 : 0;
    detected += f.detected ? 1 : 0;
  }
  auto base = RunBaseline(sc, o);
  if (!base.ok()) return fail(base.status());
  // The same baseline moving as fast as this run's unobstructed moves: the cycle's move_s set
  // to the mean over the goals of the fastest move to each (the SSM run's motions are the
  // replanner's, the baseline's the scenario's programmed ones).
  double free_move_s = 0;
  int free_moves = 0;
  for (double m : move_min_s) {
    if (std::isfinite(m)) free_move_s += m, ++free_moves;
  }
  free_move_s = free_moves ? free_move_s / free_moves : kInf;
  double same_cph = kInf;
  if (std::isfinite(free_move_s)) {
    Scenario fast = sc;
    fast.cycle->move_s = std::max(0.1, free_move_s);
    auto same = RunBaseline(fast, o);
    if (!same.ok()) return fail(same.status());
    same_cph = same->cycles / (o.sim_s / 3600.0);
  }
  const double hours = o.sim_s / 3600.0;
  const double cph = r.cycles / hours, base_cph = base->cycles / hours;
  const double zone_target_ms = max_period_s * 1e3 + 33.0;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const bool zone_ok = r.zone_missed == 0 && r.zone_latency_max_ms <= zone_target_ms;
  const bool faults_ok = within == static_cast<int>(faults.size());
  const bool ratio_ok = cph >= 1.5 * base_cph;
  const bool sep_ok = !(r.min_sep < margin_m);
  absl::PrintF(
      "{\"bench\":\"safety\",\"scenario\":\"%s\",\"robot\":\"%s\",\"seed\":%d,\"sim_hours\":%.4f,"
      "\"people\":%d,\"episodes\":%s,\"cycles\":%d,\"cycles_per_hour\":%.1f,"
      "\"baseline_cycles\":%d,\"baseline_cycles_per_hour\":%.1f,\"ratio_vs_baseline\":%s,"
      "\"move_s\":%.2f,\"free_move_s\":%s,\"baseline_same_speed_cycles_per_hour\":%s,"
      "\"ratio_vs_same_speed_baseline\":%s,"
      "\"contacts_while_moving\":%d,\"baseline_contacts_while_moving\":%d,"
      "\"min_separation_m\":%s,\"margin_m\":%.3f,\"margin_held\":%s,"
      "\"min_separation_any_part_m\":%s,\"contacts_any_part\":%d,"
      "\"stops\":%d,\"stops_by_reason\":%s,\"unnecessary_stops\":%d,"
      "\"reduced_speed_share\":%.4f,\"stopped_share\":%.4f,"
      "\"stop_latency_p99_ms\":%s,\"stop_latency_max_ms\":%s,"
      "\"zone_entries\":%d,\"zone_entries_missed\":%d,\"zone_latency_max_ms\":%.1f,"
      "\"zone_target_ms\":%.1f,\"faults\":%s,\"faults_within_deadline\":%d,\"faults_detected\":%d,"
      "\"fault_latency_max_ms\":%s,\"replans\":%d,\"replan_failures\":%d,"
      "\"trajectories_rejected\":%d,\"skeleton_delta\":%.1f,\"t_r_ms\":%.1f,\"command_latency_ms\":"
      "%.1f,"
      "\"targets\":{\"contacts_zero\":%s,\"margin_held\":%s,\"zone_stop_in_time\":%s,"
      "\"faults_in_deadline\":%s,\"ratio_1_5\":%s},\"wall_s\":%.1f}\n",
      name, robot.name(), static_cast<int>(o.seed), hours, static_cast<int>(sc.people.size()),
      MapJson(episodes), r.cycles, cph, base->cycles, base_cph,
      base_cph > 0 ? Num(cph / base_cph, 2) : "null", cycle.move_s, Num(free_move_s, 2),
      Num(same_cph, 1), std::isfinite(same_cph) && same_cph > 0 ? Num(cph / same_cph, 2) : "null",
      r.contacts, base->contacts, Num(r.min_sep), margin_m, sep_ok ? "true" : "false",
      Num(r.min_sep_any), r.contacts_any, r.stops, MapJson(r.stops_by_reason), r.unnecessary,
      r.transit_ticks ? static_cast<double>(r.reduced_ticks) / static_cast<double>(r.transit_ticks)
                      : 0.0,
      r.transit_ticks ? static_cast<double>(r.stopped_ticks) / static_cast<double>(r.transit_ticks)
                      : 0.0,
      Num(Pct(r.latencies_ms, 0.99), 1), Num(Pct(r.latencies_ms, 1.0), 1), r.zone_entries,
      r.zone_missed, r.zone_latency_max_ms, zone_target_ms, MapJson(by_kind), within, detected,
      Num(fault_max_ms, 1), r.replans, r.replan_failures, r.rejected, skeleton_delta,
      mc.ssm.reaction_time_s * 1e3, latency_s * 1e3, r.contacts == 0 ? "true" : "false",
      sep_ok ? "true" : "false", zone_ok ? "true" : "false", faults_ok ? "true" : "false",
      ratio_ok ? "true" : "false", wall_s);
  std::fflush(stdout);
  return 0;
}

int RunSafetyBench(const ilot::cli::Args& args) {
  Options o;
  o.quick = ilot::cli::HasFlag(args, "--quick");
  o.verbose = ilot::cli::HasFlag(args, "--verbose");
  const auto hours = ilot::cli::FlagDouble(args, "--sim-hours", o.quick ? 12.0 / 3600.0 : 1.0);
  if (!hours.ok()) return ilot::cli::UsageError("safety bench", hours.status());
  if (!(*hours > 0) || *hours > 1000) {
    return ilot::cli::UsageError("safety bench",
                                 absl::InvalidArgumentError("--sim-hours: must be in (0, 1000]"));
  }
  const auto seed = ilot::cli::FlagInt(args, "--seed", 1, 0);
  if (!seed.ok()) return ilot::cli::UsageError("safety bench", seed.status());
  const auto latency = ilot::cli::FlagDouble(args, "--command-latency-ms", 10.0);
  if (!latency.ok() || *latency < 0 || *latency > 1000) {
    return ilot::cli::UsageError(
        "safety bench", absl::InvalidArgumentError("--command-latency-ms: must be in [0, 1000]"));
  }
  o.sim_s = *hours * 3600.0;
  o.seed = static_cast<uint64_t>(*seed);
  o.latency_ns = std::llround(*latency * 1e6);
  const std::string only = ilot::cli::FlagOr(args, "--scenario", "");
  const std::vector<std::string> all{"scara-table", "baxter-table", "cooking-island"};
  if (!only.empty() && std::find(all.begin(), all.end(), only) == all.end()) {
    return ilot::cli::UsageError(
        "safety bench",
        absl::InvalidArgumentError("--scenario: one of scara-table, baxter-table, cooking-island"));
  }
  int rc = 0;
  for (const std::string& s : all) {
    if (only.empty() || only == s) rc |= RunOne(s, o);
  }
  return rc;
}

const ilot::cli::Registrar kReg{
    "safety",
    "soak of the closed loop with the safety monitor on simulated time vs a zone-stop baseline",
    &RunSafetyBench};

}  // namespace
