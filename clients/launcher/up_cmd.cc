// ilot up: the whole cell from one command. Starts lut-job, builds or reuses the cell's LUT
// through it (progress bar), then ilot-sim (supervised by the safety monitor), perception --sim,
// cspace, planning, safety-monitor and mission as processes on loopback with mutual TLS
// (development certificates in OUT/certs, made by scripts/dev_certs.sh when missing), each
// waited for (gRPC health SERVING) and supervised (a crashed service is logged and restarted).
// Then it submits one mission of --cycles pick-and-place tasks between the scenario's stations
// (its `cycle:` stations, else its first two), shows live progress (mission, task, phase, speed
// override, nearest person) and ends with a report (OUT/ilot-up-report.txt and .json: missions
// done, cycle times, minimum human-robot separation, time at reduced speed, protective stops with
// reasons, command latency percentiles, restarts) and a plot OUT/ilot-up.png (separation,
// override, risk over time). Ctrl-C stops everything cleanly (the report is still written).
//   ilot up [--scenario scenarios/baxter-table.yaml] [--robot FILE] [--cycles 3]
//           [--duration-s S] [--quick] [--out out] [--free-ports] [--shards 2]
//           [--safety-deadline-periods N]
// --robot: planning's robot file (default: the scenario's robot); --duration-s: end after S
// seconds of mission even if it is not done (default 0: when it ends); --quick: the LUT on a
// grid of twice the scenario's cell size (builds in seconds; perception and the monitor use the
// same grid); --free-ports: free loopback ports instead of the port table's (tests; `ilotctl
// status` then needs --addr); --safety-deadline-periods: the monitor's input watchdog in periods
// of each source (the scenario's, default 3) for a development machine too loaded to render the
// sensors in time (the cell then stops with stale:sensor:...); never on a real cell. Services'
// logs: OUT/ilot-up/<service>.{log,err}. Exit code: 0 the run ended as asked (mission completed, or
// --duration-s reached with the mission still going), 1 the cell failed or the mission was
// aborted/cancelled, 2 a bad command line, 130 interrupted.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "absl/strings/str_format.h"
#include "cell.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/grid_convert.h"
#include "ilot/scenario/scenario.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"
#include "ilot/util/text_file.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/lut.grpc.pb.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "report.h"

namespace ilot::launcher {
namespace {

namespace fs = std::filesystem;
constexpr int64_t kMs = 1000000;
constexpr char kProgram[] = "ilot up";

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void OnSignal(int) { g_interrupted = 1; }

const util::Clock& Clk() { return util::RealClock::Instance(); }

void Log(const std::string& line) {
  std::fprintf(stderr, ::isatty(2) ? "\r\033[K[ilot up] %s\n" : "[ilot up] %s\n", line.c_str());
  std::fflush(stderr);
}

// The scenario as the cell runs it: the robot file's path made absolute (the copy lives in the
// run directory) and its `cycle:` (the robot's default program) removed: the robot moves for
// missions only.
// `deadline_periods` > 0 replaces the monitor's input watchdog deadline (`safety:
// deadline_periods`, in periods of each input's source) for a development machine too slow for
// the scenario's sensor rates.
absl::StatusOr<std::string> CellScenario(const scenario::Scenario& sc, const std::string& dir,
                                         int deadline_periods) {
  auto text = util::ReadTextFile(sc.source);
  if (!text.ok()) return text.status();
  std::string s = *text;
  const std::size_t model = s.find("model:");
  if (model == std::string::npos) return absl::InvalidArgumentError(sc.source + ": no robot model");
  const std::size_t eol = s.find('\n', model);
  s.replace(model, eol - model, "model: " + fs::absolute(sc.robot_path).string());
  if (const std::size_t cycle = s.find("\n  cycle:"); cycle != std::string::npos) {
    s.erase(cycle + 1, s.find('\n', cycle + 1) - cycle);
  }
  if (deadline_periods > 0) {
    if (s.find("deadline_periods:") != std::string::npos) {
      return absl::InvalidArgumentError(sc.source +
                                        ": sets safety.deadline_periods already; "
                                        "--safety-deadline-periods cannot replace it");
    }
    const std::string line = "  deadline_periods: " + std::to_string(deadline_periods) + "\n";
    const std::size_t safety = s.find("\nsafety:");
    if (safety == std::string::npos) {
      if (!s.empty() && s.back() != '\n') s += '\n';
      s += "safety:\n" + line;
    } else {
      s.insert(s.find('\n', safety + 1) + 1, line);
    }
  }
  const std::string out = dir + "/scenario.yaml";
  std::ofstream(out) << s;
  if (!scenario::Scenario::Load(out).ok()) return absl::InternalError("cannot rewrite " + out);
  return out;
}

// The grid of twice the cell size about the same centre.
grid::WorkspaceGrid Coarse(const grid::WorkspaceGrid& g) {
  grid::WorkspaceGrid c = g;
  c.cell_m = 2 * g.cell_m;
  for (int i = 0; i < 3; ++i) {
    c.dims[i] = (g.dims[i] + 1) / 2;
    const double centre = g.origin_0[i] + g.dims[i] * g.cell_m / 2;
    c.origin_0[i] = centre - c.dims[i] * c.cell_m / 2;
  }
  return c;
}
std::string GridFlag(const grid::WorkspaceGrid& g) {
  return absl::StrFormat("%.6g,%.6g,%.6g,%.6g,%d,%d,%d", g.origin_0.x(), g.origin_0.y(),
                         g.origin_0.z(), g.cell_m, g.dims[0], g.dims[1], g.dims[2]);
}

void DrawBar(const std::string& what, double fraction, double eta_s, bool tty) {
  static int last_decile = -1;
  const int width = 40;
  const int n = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * width);
  if (tty) {
    std::fprintf(stderr, "\r\033[K%s [%s%s] %5.1f%%%s", what.c_str(), std::string(n, '#').c_str(),
                 std::string(width - n, ' ').c_str(), 100 * fraction,
                 eta_s >= 0 ? absl::StrFormat("  eta %.0f s", eta_s).c_str() : "");
  } else if (static_cast<int>(fraction * 10) != last_decile) {
    last_decile = static_cast<int>(fraction * 10);
    std::fprintf(stderr, "%s %3.0f%%\n", what.c_str(), 100 * fraction);
  }
  std::fflush(stderr);
}

// Builds or finds the LUT through lut-job; its path.
absl::StatusOr<std::string> LutThroughJob(Cell& cell, const std::string& address,
                                          const scenario::Scenario& sc,
                                          const grid::WorkspaceGrid& g, int shards,
                                          RunRecord& rec) {
  auto stub = v1::LutJobService::NewStub(cell.Channel(address));
  v1::SubmitBuildRequest req;
  req.set_robot_yaml(sc.robot_text);
  rpc::ToProto(g, req.mutable_grid());
  req.set_bodies(v1::SubmitBuildRequest::BODIES_ROBOT);
  req.set_shards(static_cast<uint32_t>(shards));
  const int64_t t0 = Clk().MonotonicNs();
  v1::SubmitBuildResponse resp;
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(30));
    const grpc::Status st = stub->SubmitBuild(&ctx, req, &resp);
    if (!st.ok()) return absl::UnavailableError("lut-job SubmitBuild: " + st.error_message());
  }
  rec.lut_cached = resp.cached();
  Log(absl::StrFormat("LUT %s for %s on %s: %s", resp.content_hash().substr(0, 12), sc.robot.name(),
                      GridFlag(g), resp.cached() ? "cached" : "building through lut-job"));
  grpc::ClientContext ctx;
  v1::WatchJobRequest w;
  w.set_job_id(resp.job_id());
  auto reader = stub->WatchJob(&ctx, w);
  std::atomic<bool> done{false};
  std::thread cancel([&] {  // Ctrl-C during the build
    while (!done && !g_interrupted) Clk().SleepFor(50 * kMs, {});
    if (g_interrupted) ctx.TryCancel();
  });
  v1::JobProgress p;
  const bool tty = ::isatty(2) != 0;
  while (reader->Read(&p)) DrawBar("LUT", p.fraction(), p.eta_seconds(), tty);
  done = true;
  cancel.join();
  if (tty) std::fprintf(stderr, "\n");
  const grpc::Status st = reader->Finish();
  if (g_interrupted) return absl::CancelledError("interrupted during the LUT build");
  if (!st.ok()) return absl::UnavailableError("lut-job WatchJob: " + st.error_message());
  if (p.state() != v1::JobProgress::STATE_DONE) {
    return absl::InternalError("LUT build failed: " + p.error());
  }
  rec.lut_seconds = Clk().MsSince(t0) / 1000;
  return p.lut().path();
}

struct Live {
  std::mutex mu;
  v1::CellTelemetry last;  // mu
  bool have = false;       // mu
  std::atomic<bool> final{false};
  v1::MissionState state = v1::MISSION_STATE_QUEUED;  // mu
  std::string reason;                                 // mu
};

int RunUp(const cli::Args& args) {
  if (cli::HasFlag(args, "--help")) {
    std::printf(
        "usage: ilot up [--scenario FILE] [--robot FILE] [--cycles N] [--duration-s S] [--quick]"
        " [--out DIR] [--free-ports] [--shards N] [--safety-deadline-periods N]\n");
    return 0;
  }
  const std::string scenario_path = cli::FlagOr(args, "--scenario", "scenarios/baxter-table.yaml");
  const auto cycles = cli::FlagInt(args, "--cycles", 3, 1, 100);
  if (!cycles.ok()) return cli::UsageError(kProgram, cycles.status());
  const auto duration = cli::FlagDouble(args, "--duration-s", 0);
  if (!duration.ok()) return cli::UsageError(kProgram, duration.status());
  if (*duration < 0 || *duration > 86400) {
    return cli::UsageError(kProgram,
                           absl::InvalidArgumentError("--duration-s: in [0, 86400] (0: no limit)"));
  }
  const auto shards = cli::FlagInt(args, "--shards", 2, 1, 64);
  if (!shards.ok()) return cli::UsageError(kProgram, shards.status());
  const bool quick = cli::HasFlag(args, "--quick");
  const std::string out = cli::FlagOr(args, "--out", "out");
  auto sc = scenario::Scenario::Load(scenario_path);
  if (!sc.ok()) return cli::UsageError(kProgram, sc.status());
  std::vector<std::string> stations;
  if (sc->cycle && sc->cycle->stations.size() >= 2) {
    for (int i : sc->cycle->stations) stations.push_back(sc->stations[static_cast<size_t>(i)].name);
  } else {
    for (const auto& s : sc->stations) stations.push_back(s.name);
  }
  if (stations.size() < 2) {
    return cli::UsageError(kProgram, absl::InvalidArgumentError(
                                         "--scenario: " + scenario_path +
                                         " has fewer than two stations to pick and place between"));
  }
  const std::string robot_path = cli::FlagOr(args, "--robot", sc->robot_path);
  const auto deadline_periods = cli::FlagInt(args, "--safety-deadline-periods", 0, 0, 100);
  if (!deadline_periods.ok()) return cli::UsageError(kProgram, deadline_periods.status());

  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  const std::string run_dir = out + "/ilot-up";
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) return cli::UsageError(kProgram, absl::InvalidArgumentError("--out: " + ec.message()));
  for (const char* f : {"mission.db", "mission.db-wal", "mission.db-shm"}) {
    fs::remove(run_dir + "/" + f, ec);
  }
  const std::string certs = fs::absolute(out + "/certs").string();
  if (!fs::exists(certs + "/ca.pem") || !fs::exists(certs + "/ops.pem")) {
    Log("development certificates: scripts/dev_certs.sh " + certs);
    util::SpawnOptions o;
    o.out = util::Stream::kFile;
    o.out_path = run_dir + "/dev_certs.log";
    o.err = util::Stream::kFile;
    o.err_path = run_dir + "/dev_certs.err";
    auto p = util::Subprocess::Spawn({"/bin/bash", "scripts/dev_certs.sh", certs}, o);
    if (!p.ok() || !p->Wait().success()) {
      std::fprintf(stderr, "ilot up: scripts/dev_certs.sh failed: %s\n",
                   Tail(run_dir + "/dev_certs.err").c_str());
      return 1;
    }
  }
  RunRecord rec;
  rec.scenario = sc->name;
  auto cell_scenario = CellScenario(*sc, run_dir, *deadline_periods);
  if (!cell_scenario.ok()) return cli::UsageError(kProgram, cell_scenario.status());
  const grid::WorkspaceGrid grid = quick ? Coarse(sc->grid) : sc->grid;
  std::vector<std::string> grid_args;
  if (quick) grid_args = {"--grid", GridFlag(grid)};

  const std::string bin = fs::canonical("/proc/self/exe").parent_path().string();
  Cell cell(bin, run_dir, certs, cli::HasFlag(args, "--free-ports"), Log);
  auto fail = [&](const absl::Status& st) {
    cell.SetStopping();
    std::fprintf(stderr, "\nilot up: %s\n", std::string(st.message()).c_str());
    cell.Stop();
    return g_interrupted ? 130 : 1;
  };
  if (auto st = cell.LoadCredentials(); !st.ok()) return fail(st);
  auto start = [&](const std::string& name, std::vector<std::string> a) {
    if (g_interrupted) return absl::StatusOr<const Process*>(absl::CancelledError("interrupted"));
    Log("starting " + name);
    return cell.Start(name, name, std::move(a));
  };
  auto lut_job = start("lut-job", {"--cache", fs::absolute(out + "/luts").string()});
  if (!lut_job.ok()) return fail(lut_job.status());
  cell.Supervise();
  auto lut = LutThroughJob(cell, (*lut_job)->address(), *sc, grid, *shards, rec);
  if (!lut.ok()) return fail(lut.status());
  rec.lut = *lut;
  // ilot-sim starts after the services that load the LUT (perception follows it with a
  // reconnecting backoff): the simulator's clock is the cell's source time, and a simulator
  // starved of CPU by their start-up falls behind the wall clock for good (every input then
  // looks stale to the safety monitor).
  auto sim_address = cell.Reserve("ilot-sim");
  if (!sim_address.ok()) return fail(sim_address.status());
  std::vector<std::string> pa{"--scenario", *cell_scenario, "--sim", *sim_address};
  pa.insert(pa.end(), grid_args.begin(), grid_args.end());
  auto perception = start("perception", pa);
  if (!perception.ok()) return fail(perception.status());
  auto cspace = start("cspace", {"--lut", *lut, "--scenario", *cell_scenario, "--perception",
                                 (*perception)->address()});
  if (!cspace.ok()) return fail(cspace.status());
  auto planning = start("planning", {"--robot", robot_path, "--cspace", (*cspace)->address(),
                                     "--perception", (*perception)->address()});
  if (!planning.ok()) return fail(planning.status());
  auto sim = start("ilot-sim", {"--scenario", *cell_scenario});
  if (!sim.ok()) return fail(sim.status());
  std::vector<std::string> ma{
      "--scenario",   *cell_scenario,           "--robot",      robot_path,
      "--perception", (*perception)->address(), "--cspace",     (*cspace)->address(),
      "--planning",   (*planning)->address(),   "--controller", (*sim)->address()};
  ma.insert(ma.end(), grid_args.begin(), grid_args.end());
  auto monitor = start("safety-monitor", ma);
  if (!monitor.ok()) return fail(monitor.status());
  auto mission = start(
      "mission", {"--scenario", *cell_scenario, "--robot", robot_path, "--db",
                  run_dir + "/mission.db", "--planning", (*planning)->address(), "--controller",
                  (*sim)->address(), "--cspace", (*cspace)->address(), "--safety",
                  (*monitor)->address(), "--perception", (*perception)->address()});
  if (!mission.ok()) return fail(mission.status());
  Log("every service SERVING (logs in " + run_dir + "); ilotctl status" +
      (cli::HasFlag(args, "--free-ports") ? " --addr ..." : "") + " --tls-dir " + certs);

  // The mission.
  auto missions = v1::MissionService::NewStub(cell.Channel((*mission)->address()));
  v1::SubmitMissionRequest req;
  for (int i = 0; i < *cycles; ++i) {
    v1::PickPlaceTask* t = req.add_tasks();
    t->mutable_pick()->set_station(stations[0]);
    t->mutable_place()->set_station(stations[1]);
  }
  req.set_priority(50);
  req.set_description(absl::StrFormat("ilot up: %d x %s -> %s", *cycles, stations[0], stations[1]));
  v1::SubmitMissionResponse sub;
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(10));
    const grpc::Status st = missions->Submit(&ctx, req, &sub);
    if (!st.ok()) return fail(absl::InternalError("mission Submit: " + st.error_message()));
  }
  rec.missions_submitted = 1;
  rec.tasks_total = *cycles;
  const uint64_t mission_id = sub.mission().id();
  Log(absl::StrFormat("mission %d submitted: %s", mission_id, req.description()));
  const int64_t t0 = Clk().MonotonicNs();
  auto since = [&] { return Clk().MsSince(t0) / 1000; };
  Live live;
  std::mutex rec_mu;

  // Streams of the run; their contexts, so that the end can cancel them.
  std::atomic<bool> ending{false};
  std::mutex ctx_mu;
  grpc::ClientContext* events_ctx = nullptr;     // ctx_mu
  grpc::ClientContext* telemetry_ctx = nullptr;  // ctx_mu
  // Mission events: cycle times, holds, the end; reconnects after the last sequence seen (a
  // restart of the mission service).
  std::thread events([&] {
    v1::WatchMissionsRequest w;
    w.set_mission_id(mission_id);
    uint64_t after = 0;
    while (!ending && !live.final) {
      grpc::ClientContext ctx;
      {
        std::lock_guard<std::mutex> lock(ctx_mu);
        events_ctx = &ctx;
        if (ending) ctx.TryCancel();
      }
      w.set_after_sequence(after);
      auto reader = missions->Watch(&ctx, w);
      v1::MissionEvent e;
      while (!ending && reader->Read(&e)) {
        after = e.header().sequence();
        std::lock_guard<std::mutex> lock(rec_mu);
        if (e.type() == v1::MISSION_EVENT_TYPE_TASK_DONE) {
          rec.cycle_times_s.push_back(e.cycle_time_s());
          ++rec.tasks_done;
          Log(absl::StrFormat("task %d done in %.2f s", e.task(), e.cycle_time_s()));
        } else if (e.type() == v1::MISSION_EVENT_TYPE_HELD) {
          rec.holds.push_back(
              absl::StrFormat("t=%.1f s task %d: %s", since(), e.task(), e.detail()));
        } else if (e.type() == v1::MISSION_EVENT_TYPE_RECOVERED) {
          Log("mission service restarted: mission recovered, task " + std::to_string(e.task()));
        }
        std::lock_guard<std::mutex> l2(live.mu);
        live.state = e.state();
        if (e.type() == v1::MISSION_EVENT_TYPE_HELD || e.type() == v1::MISSION_EVENT_TYPE_ABORTED ||
            e.type() == v1::MISSION_EVENT_TYPE_CANCELLED) {
          live.reason = e.detail();
        }
        if (e.state() == v1::MISSION_STATE_COMPLETED || e.state() == v1::MISSION_STATE_ABORTED ||
            e.state() == v1::MISSION_STATE_CANCELLED) {
          live.final = true;
        }
      }
      if (live.final) ctx.TryCancel();
      {
        std::lock_guard<std::mutex> lock(ctx_mu);
        events_ctx = nullptr;
      }
      (void)reader->Finish();
      if (!ending && !live.final) Clk().SleepFor(500 * kMs, {});
    }
  });
  // Telemetry: the samples of the report and the live line.
  std::thread telemetry([&] {
    while (!ending) {
      grpc::ClientContext ctx;
      {
        std::lock_guard<std::mutex> lock(ctx_mu);
        telemetry_ctx = &ctx;
        if (ending) ctx.TryCancel();
      }
      auto reader = missions->Telemetry(&ctx, {});
      v1::CellTelemetry t;
      while (!ending && reader->Read(&t)) {
        Sample s;
        s.t_s = since();
        s.separation_m = t.min_separation_m();
        s.override_ = t.speed_override();
        s.stop = t.protective_stop();
        for (const auto& p : t.risk()) s.risk_k = std::max(s.risk_k, p.k());
        {
          std::lock_guard<std::mutex> lock(rec_mu);
          rec.Add(s, t.stop_reason());
        }
        std::lock_guard<std::mutex> lock(live.mu);
        live.last = t;
        live.have = true;
      }
      {
        std::lock_guard<std::mutex> lock(ctx_mu);
        telemetry_ctx = nullptr;
      }
      (void)reader->Finish();
      if (!ending) Clk().SleepFor(300 * kMs, {});
    }
  });
  // Latency: the controller's last command, its sensor source time and its receipt.
  std::thread latency([&] {
    auto controller = v1::ControllerService::NewStub(cell.Channel((*sim)->address()));
    int64_t last_src = 0;
    int64_t behind_since = 0;  // monotonic ns since the simulator is > 1 s behind, 0: not
    int lag_restarts = 0;
    while (!ending) {
      grpc::ClientContext ctx;
      rpc::SetDeadline(ctx, std::chrono::milliseconds(500));
      v1::ControllerState c;
      if (controller->GetState(&ctx, {}, &c).ok()) {
        // ilot-sim that fell behind the wall clock stays behind ("not catching up"): its source
        // times are then older than every watchdog deadline of the safety monitor, which stops
        // the cell for good. Restarted, it starts again at the wall clock.
        const double lag_s = static_cast<double>(Clk().UnixNs() - c.source_time_unix_ns()) * 1e-9;
        if (lag_s > 1.0 && c.source_time_unix_ns() > 0) {
          if (behind_since == 0) behind_since = Clk().MonotonicNs();
          if (Clk().MonotonicNs() - behind_since > 3000 * kMs && lag_restarts < 3) {
            ++lag_restarts;
            Log(
                absl::StrFormat("ilot-sim is %.1f s behind the wall clock (the safety monitor "
                                "sees every input stale): restarting it",
                                lag_s));
            cell.Signal("ilot-sim", SIGTERM);
            behind_since = 0;
            Clk().SleepFor(5000 * kMs, {});
            continue;
          }
        } else {
          behind_since = 0;
        }
        const int64_t src = c.last_command_source_time_unix_ns();
        if (src > 0 && src != last_src) {
          last_src = src;
          std::lock_guard<std::mutex> lock(rec_mu);
          rec.latency_ms.push_back(
              static_cast<double>(c.last_command_receive_time_unix_ns() - src) * 1e-6);
        }
      }
      Clk().SleepFor(10 * kMs, {});
    }
  });

  // The live line until the end.
  const bool tty = ::isatty(2) != 0;
  double last_print = -10;
  while (!g_interrupted && !live.final && (*duration == 0 || since() < *duration)) {
    Clk().SleepFor(250 * kMs, {});
    std::string line;
    {
      std::lock_guard<std::mutex> lock(live.mu);
      const v1::CellTelemetry& t = live.last;
      std::string state = v1::MissionState_Name(live.state).substr(14);
      line = absl::StrFormat(
          "t %5.1f s | mission %d %-9s task %d/%d %-11s | override %.2f%s | people %d, nearest %s",
          since(), mission_id, state, std::min<int>(static_cast<int>(t.task()) + 1, *cycles),
          *cycles, t.phase(), t.speed_override(),
          t.protective_stop() ? " STOP(" + t.stop_reason() + ")" : "", t.people(),
          std::isfinite(t.min_separation_m()) && live.have
              ? absl::StrFormat("%.2f m", t.min_separation_m())
              : std::string("-"));
    }
    if (tty) {
      std::fprintf(stderr, "\r\033[K%s", line.c_str());
    } else if (since() - last_print >= 2.0) {
      std::fprintf(stderr, "%s\n", line.c_str());
      last_print = since();
    }
    std::fflush(stderr);
  }
  if (tty) std::fprintf(stderr, "\n");
  rec.interrupted = g_interrupted != 0;
  if (rec.interrupted) Log("interrupted: stopping the cell");
  rec.duration_s = since();
  ending = true;
  {
    std::lock_guard<std::mutex> lock(ctx_mu);
    if (events_ctx) events_ctx->TryCancel();
    if (telemetry_ctx) telemetry_ctx->TryCancel();
  }
  telemetry.join();
  latency.join();
  events.join();
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(5));
    v1::GetMissionRequest g;
    g.set_id(mission_id);
    v1::Mission m;
    std::lock_guard<std::mutex> lock(live.mu);
    if (missions->Get(&ctx, g, &m).ok()) {
      live.state = m.state();
      live.reason = m.reason();
    }
  }
  cell.SetStopping();
  rec.restarts = cell.RestartLog();
  cell.Stop();
  Log("every service stopped");

  rec.mission_state = v1::MissionState_Name(live.state).substr(14);
  rec.mission_reason = live.reason;
  rec.missions_done = live.state == v1::MISSION_STATE_COMPLETED ? 1 : 0;
  rec.Finish(rec.duration_s);
  const Summary s = Summarise(rec);
  const std::string png = out + "/ilot-up.png";
  const absl::Status plotted = WritePlot(rec, png);
  const std::string text = ReportText(rec, s, plotted.ok() ? png : "(failed)");
  std::printf("%s", text.c_str());
  std::ofstream(out + "/ilot-up-report.txt") << text;
  std::ofstream(out + "/ilot-up-report.json") << ReportJson(rec, s, png) << "\n";
  if (!plotted.ok()) {
    std::fprintf(stderr, "ilot up: %s\n", std::string(plotted.message()).c_str());
    return 1;
  }
  if (rec.interrupted) return 130;
  if (live.state == v1::MISSION_STATE_ABORTED || live.state == v1::MISSION_STATE_CANCELLED) {
    return 1;
  }
  return live.state == v1::MISSION_STATE_COMPLETED || *duration > 0 ? 0 : 1;
}

const cli::Registrar kReg{"up", "the whole cell: services, LUT, a mission, live view, report",
                          &RunUp};

}  // namespace
}  // namespace ilot::launcher
