// ilot-bench e2e: the real services as separate processes over gRPC on loopback, with mutual TLS
// as in production: ilot-sim (supervised, real time) -> perception --sim -> cspace --perception
// -> planning -> safety-monitor -> ilot-sim. baxter-table at its sensor rates; planning is sent
// to the scenario's stations in turn (the monitor forwards its trajectories), and the robot moves.
// Latency: for every sensor source timestamp that reaches the controller in a command (the speed
// override derived from a grid update, or a trajectory planned on it), the time from that
// timestamp to the controller's receipt of the first such command; read by polling the
// controller's state (last command's source and receive times) every 2 ms, so a command replaced
// within 2 ms may be missed (then the later one counts: an over-estimate).
// Fields: p50_ms, p99_ms, max_ms (all commands), perception_published_p50/p99_ms (sensor timestamp
// -> perception's grid delta sent, the first stage), sim_overruns (simulation steps that ran late:
// frames then leave late), frames (depth frames and scans perception accepted), dropped (frames the
// simulator dropped for a slow subscriber plus those perception rejected), commands_seen,
// duration_s. Target (issue 11): p99 <= 33 ms, 0 dropped.
//   ilot-bench e2e [--seconds 60] [--quick]   (--quick: 15 s on the 5 cm grid, built if missing;
//                                               the full run: the 2.5 cm LUT of the README)
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/cspace/run_source.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/lut_file.h"
#include "ilot/lut/lut_request.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/security.h"
#include "ilot/scenario/scenario.h"
#include "ilot/util/cli.h"
#include "ilot/util/subprocess.h"
#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/perception.grpc.pb.h"
#include "ilot/v1/planning.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"

namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

constexpr char kScenario[] = "scenarios/baxter-table.yaml";
constexpr char kRobot[] = "robots/baxter-right.yaml";
constexpr char kLut[] = "out/luts/baxter-right.lut";
// --quick: the 5 cm grid of the same volume (the LUT builds in seconds; replan_bench shares it).
constexpr char kQuickLut[] = "out/luts/baxter-right-5cm.lut";
constexpr char kQuickGrid[] = "-1.025,-1.025,-0.675,0.05,41,41,31";

int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    port = ntohs(a.sin_port);
  }
  ::close(fd);
  return port;
}

// GET http://127.0.0.1:port/metrics, the value of the first sample of `name` summed over labels.
double Metric(int port, const std::string& name) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string body;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
    const std::string req = "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n";
    if (::write(fd, req.data(), req.size()) == static_cast<ssize_t>(req.size())) {
      char buf[4096];
      for (ssize_t n; (n = ::read(fd, buf, sizeof(buf))) > 0;)
        body.append(buf, static_cast<size_t>(n));
    }
  }
  ::close(fd);
  double sum = 0;
  std::size_t at = 0;
  while ((at = body.find("\n" + name, at)) != std::string::npos) {
    at += 1;
    const std::size_t eol = body.find('\n', at);
    const std::string line = body.substr(at, eol - at);
    const char c = line.size() > name.size() ? line[name.size()] : ' ';
    if (c == ' ' || c == '{') sum += std::strtod(line.substr(line.rfind(' ') + 1).c_str(), nullptr);
  }
  return sum;
}

struct Service {
  std::string name;
  int port = 0, metrics = 0;
  ilot::util::Subprocess proc;
  std::string address() const { return "127.0.0.1:" + std::to_string(port); }
};

class Cell {
 public:
  explicit Cell(std::string bin, std::string dir) : bin_(std::move(bin)), dir_(std::move(dir)) {}

  absl::Status Certs() {
    ilot::util::SpawnOptions o;
    o.out = ilot::util::Stream::kFile;
    o.out_path = dir_ + "/dev_certs.log";
    auto p =
        ilot::util::Subprocess::Spawn({"/bin/bash", "scripts/dev_certs.sh", dir_ + "/certs"}, o);
    if (!p.ok()) return p.status();
    if (p->Wait().exit_code() != 0) return absl::InternalError("scripts/dev_certs.sh failed");
    ilot::rpc::Security s;
    s.ca_path = dir_ + "/certs/ca.pem";
    s.cert_path = dir_ + "/certs/ops.pem";
    s.key_path = dir_ + "/certs/ops.key";
    auto c = ilot::rpc::Credentials::Load(s);
    if (!c.ok()) return c.status();
    ops_ = *std::move(c);
    return absl::OkStatus();
  }

  absl::StatusOr<Service*> Start(const std::string& name, const std::string& binary,
                                 std::vector<std::string> args) {
    auto svc = std::make_unique<Service>();
    svc->name = name;
    svc->port = FreePort();
    svc->metrics = FreePort();
    std::vector<std::string> argv{bin_ + "/" + binary};
    argv.insert(argv.end(), args.begin(), args.end());
    for (const std::string& a :
         {std::string("--listen"), svc->address(), std::string("--metrics-listen"),
          "127.0.0.1:" + std::to_string(svc->metrics), std::string("--tls-dir"), dir_ + "/certs"}) {
      argv.push_back(a);
    }
    ilot::util::SpawnOptions o;
    o.out = ilot::util::Stream::kFile;
    o.out_path = dir_ + "/" + name + ".log";
    o.err = ilot::util::Stream::kFile;
    o.err_path = dir_ + "/" + name + ".err";
    auto p = ilot::util::Subprocess::Spawn(argv, o);
    if (!p.ok()) return p.status();
    svc->proc = *std::move(p);
    auto health = grpc::health::v1::Health::NewStub(Channel(svc->address()));
    for (int i = 0; i < 600; ++i) {
      grpc::ClientContext ctx;
      ilot::rpc::SetDeadline(ctx, milliseconds(500));
      grpc::health::v1::HealthCheckRequest req;
      grpc::health::v1::HealthCheckResponse resp;
      if (health->Check(&ctx, req, &resp).ok() &&
          resp.status() == grpc::health::v1::HealthCheckResponse::SERVING) {
        services_.push_back(std::move(svc));
        return services_.back().get();
      }
      if (svc->proc.TryWait()) break;
      std::this_thread::sleep_for(milliseconds(100));
    }
    return absl::UnavailableError(name + " did not start: see " + dir_ + "/" + name + ".err");
  }

  std::shared_ptr<grpc::Channel> Channel(const std::string& address) const {
    return ilot::rpc::MakeChannel(address, *ops_);
  }

  ~Cell() {
    for (auto it = services_.rbegin(); it != services_.rend(); ++it) {
      (*it)->proc.Kill(SIGTERM);
      (*it)->proc.Wait();
    }
  }

 private:
  std::string bin_, dir_;
  std::shared_ptr<const ilot::rpc::Credentials> ops_;
  std::vector<std::unique_ptr<Service>> services_;
};

double Pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

int RunE2eBench(const ilot::cli::Args& args) {
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const absl::StatusOr<double> seconds =
      ilot::cli::FlagDouble(args, "--seconds", quick ? 15.0 : 60.0);
  if (!seconds.ok() || *seconds < 5 || *seconds > 3600) {
    return ilot::cli::UsageError(
        "ilot-bench e2e",
        seconds.ok() ? absl::InvalidArgumentError("--seconds: in [5, 3600]") : seconds.status());
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "ilot-bench e2e: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  const std::string lut = quick ? kQuickLut : kLut;
  std::vector<std::string> grid_args;  // perception's and the monitor's grid: the LUT's
  if (quick) {
    grid_args = {"--grid", kQuickGrid};
    auto robot = ilot::robot::RobotModel::Load(kRobot);
    auto grid = ilot::grid::ParseGrid(kQuickGrid);
    if (!robot.ok() || !grid.ok()) return fail(robot.ok() ? grid.status() : robot.status());
    if (!ilot::cspace::RunSource::Open(lut, ilot::lut::ContentHash(*robot, *grid, {})).ok()) {
      std::fprintf(stderr, "e2e bench: building %s\n", lut.c_str());
      std::error_code ec;
      fs::create_directories(fs::path(lut).parent_path(), ec);
      ilot::lut::BuildOptions o;
      o.grid = *grid;
      o.threads = 2;
      if (auto st = ilot::lut::BuildLut(*robot, o, lut); !st.ok()) return fail(st.status());
    }
  } else if (!fs::exists(lut)) {
    return fail(absl::NotFoundError(lut + " missing: build it first (README, \"The LUT\")"));
  }
  auto scenario = ilot::scenario::Scenario::Load(kScenario);
  if (!scenario.ok()) return fail(scenario.status());
  const std::string bin = fs::canonical("/proc/self/exe").parent_path().string();
  const std::string dir =
      (fs::temp_directory_path() / ("ilot_e2e_" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  Cell cell(bin, dir);
  if (auto st = cell.Certs(); !st.ok()) return fail(st);
  auto sim = cell.Start("ilot-sim", "ilot-sim", {"--scenario", kScenario});
  if (!sim.ok()) return fail(sim.status());
  auto perception =
      cell.Start("perception", "perception", {"--scenario", kScenario, "--sim", (*sim)->address()});
  if (!perception.ok()) return fail(perception.status());
  auto cspace =
      cell.Start("cspace", "cspace",
                 {"--lut", lut, "--scenario", kScenario, "--perception", (*perception)->address()});
  if (!cspace.ok()) return fail(cspace.status());
  auto planning =
      cell.Start("planning", "planning", {"--robot", kRobot, "--cspace", (*cspace)->address()});
  if (!planning.ok()) return fail(planning.status());
  auto monitor = cell.Start("safety-monitor", "safety-monitor",
                            {"--scenario", kScenario, "--perception", (*perception)->address(),
                             "--cspace", (*cspace)->address(), "--planning", (*planning)->address(),
                             "--controller", (*sim)->address()});
  if (!monitor.ok()) return fail(monitor.status());

  auto controller = ilot::v1::ControllerService::NewStub(cell.Channel((*sim)->address()));
  auto planner = ilot::v1::PlanningService::NewStub(cell.Channel((*planning)->address()));
  auto pstats = ilot::v1::PerceptionService::NewStub(cell.Channel((*perception)->address()));
  auto stats = [&] {
    grpc::ClientContext ctx;
    ilot::rpc::SetDeadline(ctx, milliseconds(2000));
    ilot::v1::PerceptionStats s;
    (void)pstats->GetStats(&ctx, {}, &s);
    return s;
  };
  // Goals: the scenario's cycle stations in turn, in planning joints.
  const ilot::robot::RobotModel& robot = scenario->robot;
  std::vector<std::vector<double>> goals;
  if (scenario->cycle) {
    for (int st : scenario->cycle->stations) {
      std::vector<double> g;
      for (const ilot::robot::CSpaceAxis& ax : robot.axes()) {
        g.push_back(
            scenario->stations[static_cast<std::size_t>(st)].q[static_cast<std::size_t>(ax.joint)]);
      }
      goals.push_back(std::move(g));
    }
  }
  auto set_goal = [&](const std::vector<double>& g) {
    grpc::ClientContext ctx;
    ilot::rpc::SetDeadline(ctx, milliseconds(2000));
    ilot::v1::SetGoalRequest req;
    for (double v : g) req.mutable_joints()->add_values(v);
    ilot::v1::SetGoalResponse resp;
    return planner->SetGoal(&ctx, req, &resp).ok();
  };
  // Stage: sensor timestamp -> perception's delta published (its header), read beside the monitor.
  std::mutex stage_mu;
  std::vector<double> perception_ms;
  std::atomic<bool> measuring{false};
  grpc::ClientContext grid_ctx;
  auto grid_reader = pstats->GridUpdates(&grid_ctx, {});
  std::thread grid_thread([&] {
    ilot::v1::GridDelta d;
    while (grid_reader->Read(&d)) {
      if (!measuring.load() || d.snapshot()) continue;
      std::lock_guard<std::mutex> lock(stage_mu);
      perception_ms.push_back(static_cast<double>(d.header().publish_time_unix_ns() -
                                                  d.header().source_time_unix_ns()) *
                              1e-6);
    }
  });
  // Let the cell settle (first snapshots, TLS handshakes), then measure.
  std::this_thread::sleep_for(milliseconds(3000));
  measuring.store(true);
  const double overruns_before = Metric((*sim)->metrics, "ilot_sim_overruns_total");
  const ilot::v1::PerceptionStats before = stats();
  const double sim_dropped_before = Metric((*sim)->metrics, "ilot_sim_dropped_total");
  std::map<int64_t, int64_t> first_receive;  // source time -> first receive at the controller
  std::size_t goal = 0, goals_sent = 0;
  if (!goals.empty() && set_goal(goals[0])) ++goals_sent;
  auto goal_since = Clock::now();
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(*seconds);
  uint64_t polls = 0, poll_errors = 0;
  while (Clock::now() < end) {
    grpc::ClientContext ctx;
    ilot::rpc::SetDeadline(ctx, milliseconds(500));
    ilot::v1::ControllerState c;
    if (controller->GetState(&ctx, {}, &c).ok()) {
      ++polls;
      const int64_t src = c.last_command_source_time_unix_ns();
      if (src > 0) first_receive.try_emplace(src, c.last_command_receive_time_unix_ns());
      // Next station once this one is reached (or after 8 s).
      double err = 0;
      if (!goals.empty()) {
        for (std::size_t i = 0; i < robot.axes().size(); ++i) {
          err =
              std::max(err, std::abs(c.positions_rad_or_m(robot.axes()[i].joint) - goals[goal][i]));
        }
        if (err < 0.05 || Clock::now() - goal_since > std::chrono::seconds(8)) {
          goal = (goal + 1) % goals.size();
          if (set_goal(goals[goal])) ++goals_sent;
          goal_since = Clock::now();
        }
      }
    } else {
      ++poll_errors;
    }
    std::this_thread::sleep_for(milliseconds(2));
  }
  measuring.store(false);
  grid_ctx.TryCancel();
  grid_thread.join();
  const double overruns = Metric((*sim)->metrics, "ilot_sim_overruns_total") - overruns_before;
  const ilot::v1::PerceptionStats after = stats();
  const double sim_dropped = Metric((*sim)->metrics, "ilot_sim_dropped_total") - sim_dropped_before;
  std::vector<double> latency_ms;
  for (const auto& [src, recv] : first_receive) {
    latency_ms.push_back(static_cast<double>(recv - src) * 1e-6);
  }
  const uint64_t frames = after.accepted_frames() - before.accepted_frames();
  const uint64_t rejected = after.rejected() - before.rejected();
  const double p99 = Pct(latency_ms, 0.99);
  const uint64_t dropped = rejected + static_cast<uint64_t>(std::max(0.0, sim_dropped));
  std::printf(
      "{\"bench\":\"e2e\",\"scenario\":\"%s\",\"transport\":\"mtls\",\"duration_s\":%.1f,"
      "\"p50_ms\":%.2f,\"p99_ms\":%.2f,\"max_ms\":%.2f,\"commands_seen\":%zu,\"frames\":%llu,"
      "\"dropped\":%llu,\"sim_dropped\":%.0f,\"perception_rejected\":%llu,\"goals_sent\":%zu,"
      "\"polls\":%llu,\"poll_errors\":%llu,\"perception_published_p50_ms\":%.2f,"
      "\"perception_published_p99_ms\":%.2f,\"sim_overruns\":%.0f,\"target_p99_ms\":33,"
      "\"meets_target\":%s}\n",
      scenario->name.c_str(), *seconds, Pct(latency_ms, 0.5), p99, Pct(latency_ms, 1.0),
      latency_ms.size(), static_cast<unsigned long long>(frames),
      static_cast<unsigned long long>(dropped), sim_dropped,
      static_cast<unsigned long long>(rejected), goals_sent, static_cast<unsigned long long>(polls),
      static_cast<unsigned long long>(poll_errors), Pct(perception_ms, 0.5),
      Pct(perception_ms, 0.99), overruns,
      p99 <= 33.0 && dropped == 0 && !latency_ms.empty() ? "true" : "false");
  std::error_code ec;
  if (!quick) fs::remove_all(dir, ec);
  return latency_ms.empty() ? 1 : 0;
}
const ilot::cli::Registrar kReg{
    "e2e",
    "the cell's services as processes over gRPC + mTLS: sensor timestamp -> gated command "
    "latency at the controller",
    &RunE2eBench};

}  // namespace
