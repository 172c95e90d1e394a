// `ilot-bench load [--quick] [--duration-s S] [--clients N] [--slow-readers N]
//                  [--submit-interval-ms MS] [--rss-limit-mb MB] [--tls-dir DIR] [--bin-dir DIR]`
// The whole cell (ilot-sim, perception, cspace, planning, safety-monitor, mission as processes
// on loopback with mutual TLS; scara-table on a 5 cm grid) under MES load: N clients (default
// 50, each its own caller: a bearer token `mes load-NN`, so each has its own submission rate
// bucket) each submit a mission every MS ms (default 1000) and Get one, and each follows every
// event of the cell with clients/mes FollowEvents; plus slow readers (default 10) that read a
// Watch stream at 10 events a second. For S seconds (default 60; --quick 15). Prints JSON lines:
// the p50/p99/max latency of Submit and Get, the peak RSS (VmHWM) of every service, and the
// event check: every client's stream must hold every sequence number from 1 to the end, no gap
// and no duplicate (slow readers: no gap in what they read). Exit 1 when an event is lost or
// duplicated, a service's peak RSS passes --rss-limit-mb (default 256) or a service died.
// Certificates: --tls-dir (made by scripts/dev_certs.sh into a temporary directory when absent).
// Binaries: --bin-dir (default: the directory of ilot-bench itself).
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/lut_file.h"
#include "ilot/mes/mes_client.h"
#include "ilot/robot/robot_model.h"
#include "ilot/rpc/client.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"
#include "ilot/util/hash.h"
#include "service_process.h"

namespace {

namespace v1 = ilot::v1;
constexpr char kCoarseGrid[] = "-0.6,-0.7,-0.25,0.05,32,32,18";
constexpr char kPlanningRobot[] = "robots/abb-irb910sc-2d.yaml";
constexpr char kScenario[] = "scenarios/scara-table.yaml";

const ilot::util::Clock& Clk() { return ilot::util::RealClock::Instance(); }

struct Latencies {
  std::mutex mu;
  std::vector<double> ms;
  int errors = 0, rate_limited = 0;
  void Add(double v) {
    std::lock_guard<std::mutex> lock(mu);
    ms.push_back(v);
  }
  void Error(bool limited) {
    std::lock_guard<std::mutex> lock(mu);
    ++errors;
    rate_limited += limited ? 1 : 0;
  }
  void Print(const char* op) {
    std::lock_guard<std::mutex> lock(mu);
    std::sort(ms.begin(), ms.end());
    auto q = [&](double p) {
      return ms.empty() ? 0.0 : ms[std::min(ms.size() - 1, static_cast<size_t>(p * ms.size()))];
    };
    std::printf(
        "{\"bench\": \"load\", \"op\": \"%s\", \"n\": %zu, \"errors\": %d, \"rate_limited\": %d, "
        "\"p50_ms\": %.2f, \"p99_ms\": %.2f, \"max_ms\": %.2f}\n",
        op, ms.size(), errors, rate_limited, q(0.5), q(0.99), ms.empty() ? 0.0 : ms.back());
  }
};

// Every sequence number from 1 to the last, once each: the count of numbers missing and of
// numbers seen twice or out of order.
struct SeqCheck {
  uint64_t last = 0, gaps = 0, duplicates = 0, count = 0;
  void Add(uint64_t s) {
    ++count;
    if (s <= last) {
      ++duplicates;
      return;
    }
    gaps += s - last - 1;
    last = s;
  }
};

// VmHWM (peak resident set) of `pid`, MiB; -1 when unreadable.
double PeakRssMb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return -1;
}

std::string SelfDir() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? "." : p.parent_path().string();
}

int Run(const ilot::cli::Args& args) {
  using ilot::cli::UsageError;
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const auto duration = ilot::cli::FlagDouble(args, "--duration-s", quick ? 15 : 60);
  const auto clients = ilot::cli::FlagInt(args, "--clients", 50, 1, 500);
  const auto slow = ilot::cli::FlagInt(args, "--slow-readers", 10, 0, 500);
  const auto interval = ilot::cli::FlagInt(args, "--submit-interval-ms", 1000, 1, 60000);
  const auto rss_limit = ilot::cli::FlagDouble(args, "--rss-limit-mb", 256);
  for (const absl::Status& st : {duration.status(), clients.status(), slow.status(),
                                 interval.status(), rss_limit.status()}) {
    if (!st.ok()) return UsageError("ilot-bench load", st);
  }
  if (!(*duration > 0 && *duration <= 3600)) {
    return UsageError("ilot-bench load",
                      absl::InvalidArgumentError("--duration-s: must be in (0, 3600]"));
  }
  const std::string dir = ilot::testing::FreshTempDir("load_bench");
  ilot::testing::BinDirSetting() = ilot::cli::FlagOr(args, "--bin-dir", SelfDir());
  if (auto tls = ilot::cli::Flag(args, "--tls-dir")) {
    ilot::testing::TlsDirSetting() = *tls;
  } else {
    ilot::testing::TlsDirSetting() = dir + "/certs";
    const std::string cmd = "bash scripts/dev_certs.sh " + dir + "/certs >/dev/null";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "ilot-bench load: %s failed (run from the source tree)\n", cmd.c_str());
      return 1;
    }
  }
  const std::string tls = ilot::testing::TlsDir();

  // One bearer token per client: role mes, name load-NN.
  std::mt19937_64 rng(std::random_device{}());
  std::ofstream tokens(dir + "/tokens");
  for (int i = 0; i < *clients; ++i) {
    const std::string token = absl::StrFormat("%016x%016x", rng(), rng());
    std::ofstream(absl::StrFormat("%s/token-%02d", dir, i)) << token;
    ilot::util::Sha256 h;
    h.Update(token);
    tokens << absl::StrFormat("mes load-%02d sha256:%s\n", i, h.HexDigest());
  }
  tokens.close();

  // The coarse SCARA LUT (seconds).
  auto model = ilot::robot::RobotModel::Load(kPlanningRobot);
  auto grid = ilot::grid::ParseGrid(kCoarseGrid);
  if (!model.ok() || !grid.ok()) {
    std::fprintf(stderr, "ilot-bench load: %s\n",
                 std::string((model.ok() ? grid.status() : model.status()).message()).c_str());
    return 1;
  }
  ilot::lut::BuildOptions bo;
  bo.grid = *grid;
  const std::string lut = dir + "/scara-coarse.lut";
  if (auto st = ilot::lut::BuildLut(*model, bo, lut); !st.ok()) {
    std::fprintf(stderr, "ilot-bench load: %s\n", std::string(st.status().message()).c_str());
    return 1;
  }
  ilot::testing::CellConfig config;
  config.scenario = kScenario;
  config.lut = lut;
  config.planning_robot = kPlanningRobot;
  config.grid = kCoarseGrid;
  config.db = dir + "/cell.db";
  config.mission_args = {"--tokens", dir + "/tokens", "--move-timeout-s", "5"};
  ilot::testing::CellProcesses cell(config);
  if (!cell.Start()) {
    std::fprintf(stderr, "ilot-bench load: the cell did not start\n%s\n", cell.Logs().c_str());
    return 1;
  }
  const std::string address = cell.mission->address();
  std::fprintf(stderr,
               "ilot-bench load: cell up (mission at %s); %d clients, %d slow readers, %.0f s\n",
               address.c_str(), *clients, *slow, *duration);

  Latencies submit_ms, get_ms;
  std::atomic<bool> stop_submit{false}, stop_watch{false};
  std::vector<SeqCheck> watched(static_cast<size_t>(*clients));
  std::vector<SeqCheck> slow_read(static_cast<size_t>(*slow));
  std::vector<std::thread> threads;
  std::vector<std::unique_ptr<ilot::mes::MesClient>> mes;
  for (int i = 0; i < *clients; ++i) {
    ilot::rpc::Security s;
    s.ca_path = tls + "/ca.pem";
    s.token_path = absl::StrFormat("%s/token-%02d", dir, i);
    auto creds = ilot::rpc::Credentials::Load(s);
    if (!creds.ok()) {
      std::fprintf(stderr, "ilot-bench load: %s\n", std::string(creds.status().message()).c_str());
      return 1;
    }
    mes.push_back(
        std::make_unique<ilot::mes::MesClient>(ilot::rpc::MakeChannel(address, **creds), [] {
          ilot::mes::ClientOptions o;
          o.retry_backoff = std::chrono::milliseconds(100);
          return o;
        }()));
  }
  for (int i = 0; i < *clients; ++i) {
    ilot::mes::MesClient* c = mes[static_cast<size_t>(i)].get();
    SeqCheck* check = &watched[static_cast<size_t>(i)];
    threads.emplace_back([c, check, &stop_watch] {
      (void)c->FollowEvents(
          0, 0,
          [check](const v1::MissionEvent& e) {
            check->Add(e.header().sequence());
            return true;
          },
          &stop_watch);
    });
    threads.emplace_back([c, i, &submit_ms, &get_ms, &stop_submit, interval = *interval] {
      std::vector<uint64_t> mine;
      int64_t next = Clk().MonotonicNs() + static_cast<int64_t>(i) * interval * 1'000'000 / 50;
      for (int n = 0; !stop_submit; ++n) {
        Clk().SleepUntil(next, {});
        next += static_cast<int64_t>(interval) * 1'000'000;
        v1::SubmitMissionRequest req;
        auto* task = req.add_tasks();
        task->mutable_pick()->set_station("pick");
        task->mutable_place()->set_station("place");
        req.set_priority(n % 100);
        req.set_idempotency_key(absl::StrFormat("load-%02d-%d", i, n));
        int64_t t0 = Clk().MonotonicNs();
        auto r = c->Submit(req);
        if (r.ok()) {
          submit_ms.Add(Clk().MsSince(t0));
          mine.push_back(r->mission().id());
        } else {
          submit_ms.Error(absl::IsResourceExhausted(r.status()));
        }
        if (mine.empty()) continue;
        t0 = Clk().MonotonicNs();
        auto g = c->Get(mine[static_cast<size_t>(n) % mine.size()]);
        if (g.ok()) {
          get_ms.Add(Clk().MsSince(t0));
        } else {
          get_ms.Error(false);
        }
      }
    });
  }
  for (int i = 0; i < *slow; ++i) {
    SeqCheck* check = &slow_read[static_cast<size_t>(i)];
    threads.emplace_back([check, &address, &stop_watch] {
      auto stub = v1::MissionService::NewStub(ilot::testing::Channel(address, "mes"));
      grpc::ClientContext ctx;
      auto reader = stub->Watch(&ctx, v1::WatchMissionsRequest());
      v1::MissionEvent e;
      while (!stop_watch && reader->Read(&e)) {
        check->Add(e.header().sequence());
        Clk().SleepFor(100'000'000, {});  // 10 events a second: far behind the cell
      }
      ctx.TryCancel();
      reader->Finish();
    });
  }
  Clk().SleepFor(static_cast<int64_t>(*duration * 1e9), {});
  stop_submit = true;
  // Peak RSS while the load was on (VmHWM keeps the peak).
  std::vector<std::pair<std::string, double>> rss;
  for (const auto& [name, p] : cell.All()) rss.emplace_back(name, PeakRssMb(p->pid()));
  // Let the watchers catch up with the newest event (the executor keeps adding some).
  uint64_t newest = 0;
  {
    auto stub = v1::MissionService::NewStub(ilot::testing::Channel(address, "ops"));
    grpc::ClientContext ctx;
    ilot::rpc::SetDeadline(ctx, std::chrono::seconds(3));
    auto reader = stub->Watch(&ctx, v1::WatchMissionsRequest());
    v1::MissionEvent e;
    while (reader->Read(&e)) newest = e.header().sequence();
    reader->Finish();
  }
  const int64_t catch_up = Clk().MonotonicNs();
  auto behind = [&] {
    for (const SeqCheck& w : watched) {
      if (w.last < newest) return true;
    }
    return false;
  };
  while (behind() && Clk().MsSince(catch_up) < 30'000) Clk().SleepFor(50'000'000, {});
  stop_watch = true;
  for (std::thread& t : threads) t.join();

  submit_ms.Print("Submit");
  get_ms.Print("Get");
  bool ok = true;
  for (const auto& [name, mb] : rss) {
    const bool within = mb > 0 && mb <= *rss_limit;
    ok &= within;
    std::printf(
        "{\"bench\": \"load\", \"service\": \"%s\", \"peak_rss_mb\": %.1f, "
        "\"limit_mb\": %.0f, \"ok\": %s}\n",
        name.c_str(), mb, *rss_limit, within ? "true" : "false");
  }
  uint64_t gaps = 0, dups = 0, short_of_newest = 0, min_events = UINT64_MAX;
  for (const SeqCheck& w : watched) {
    gaps += w.gaps;
    dups += w.duplicates;
    short_of_newest += w.last < newest ? 1 : 0;
    min_events = std::min(min_events, w.count);
  }
  uint64_t slow_gaps = 0, slow_dups = 0, slow_min = UINT64_MAX;
  for (const SeqCheck& w : slow_read) {
    slow_gaps += w.gaps;
    slow_dups += w.duplicates;
    slow_min = std::min(slow_min, w.count);
  }
  const bool events_ok = gaps == 0 && dups == 0 && short_of_newest == 0 && slow_gaps == 0 &&
                         slow_dups == 0 && newest > 0;
  ok &= events_ok;
  std::printf(
      "{\"bench\": \"load\", \"events\": %llu, \"watchers\": %d, \"gaps\": %llu, "
      "\"duplicates\": %llu, \"watchers_behind\": %llu, \"min_events_per_watcher\": %llu, "
      "\"slow_readers\": %d, \"slow_gaps\": %llu, \"slow_duplicates\": %llu, "
      "\"min_events_per_slow_reader\": %llu, \"ok\": %s}\n",
      static_cast<unsigned long long>(newest), *clients, static_cast<unsigned long long>(gaps),
      static_cast<unsigned long long>(dups), static_cast<unsigned long long>(short_of_newest),
      static_cast<unsigned long long>(min_events == UINT64_MAX ? 0 : min_events), *slow,
      static_cast<unsigned long long>(slow_gaps), static_cast<unsigned long long>(slow_dups),
      static_cast<unsigned long long>(slow_min == UINT64_MAX ? 0 : slow_min),
      events_ok ? "true" : "false");
  for (const auto& [name, p] : cell.All()) {
    if (!p->running()) {
      std::fprintf(stderr, "ilot-bench load: %s died\n%s\n", name.c_str(), p->log().c_str());
      ok = false;
    }
  }
  std::printf(
      "{\"bench\": \"load\", \"duration_s\": %.0f, \"clients\": %d, \"submit_interval_ms\": "
      "%d, \"ok\": %s}\n",
      *duration, *clients, *interval, ok ? "true" : "false");
  std::fflush(stdout);
  return ok ? 0 : 1;
}

const ilot::cli::Registrar kReg{
    "load", "the whole cell under 50 MES clients and 10 slow readers: latency, RSS, no event lost",
    &Run};

}  // namespace
