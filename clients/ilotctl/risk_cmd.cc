// ilotctl risk watch [--server ADDR|NAME] [--period-ms 250] [--count N] [--json]: a live table of
// the safety monitor's Risk stream (proto/ilot/v1/safety.proto): speed override, protective stop
// and per control point the separation to the nearest person, the allowed speed and Fischer's
// K = S x P. One line per --period-ms (the stream runs at the monitor's tick rate; the newest
// sample of each period is shown), --json: the sample as JSON, one per line. Ends after --count
// lines, with Ctrl-C (exit 0) or when the stream fails (exit 1).
// ilotctl telemetry watch [--server ADDR|NAME] [--period-ms 250] [--count N] [--json]: the same
// for the mission service's Telemetry stream (mission, task, phase, override, people, nearest
// person, joints).
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "absl/strings/str_format.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "ilot/v1/safety.grpc.pb.h"
#include "watch_util.h"

namespace ilot {
namespace {

struct WatchFlags {
  std::string server;
  bool json = false;
  int period_ms = 250;
  int count = 0;
};

// Parses the flags of `<program> watch`; nullopt after printing a usage error (*rc set).
std::optional<WatchFlags> ParseWatch(const cli::Args& args, const std::string& program,
                                     std::string_view default_server, int* rc) {
  const std::string usage = "usage: " + program +
                            " watch [--server ADDR|NAME] [--period-ms N] [--count N] [--json] "
                            "[--identity NAME] [TLS flags]";
  if (args.empty() || args[0] != "watch") {
    *rc = cli::UsageError(
        program, absl::InvalidArgumentError(
                     args.empty() ? usage : "unknown sub-command '" + args[0] + "'\n" + usage));
    return std::nullopt;
  }
  const cli::Args rest(args.begin() + 1, args.end());
  WatchFlags f;
  f.json = cli::HasFlag(rest, "--json");
  f.server = rpc::ports::ResolveAddress(cli::FlagOr(rest, "--server", std::string(default_server)));
  auto period = cli::FlagInt(rest, "--period-ms", 250, 0, 60000);
  auto count = cli::FlagInt(rest, "--count", 0, 0);
  if (!period.ok() || !count.ok()) {
    *rc = cli::UsageError(program, !period.ok() ? period.status() : count.status());
    return std::nullopt;
  }
  f.period_ms = *period;
  f.count = *count;
  return f;
}

std::string Metres(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

// Reads `reader` until --count lines, Ctrl-C or the end; `show(msg)` prints one line.
// `header` (tables only) is printed before the first line, so a failed stream prints none.
template <typename Msg, typename Reader, typename Show>
int Follow(const std::string& what, const WatchFlags& f, grpc::ClientContext& ctx,
           const ctl::WatchGuard& guard, Reader& reader, const std::string& header, Show show) {
  const util::Clock& clock = util::RealClock::Instance();
  int64_t last_ns = 0;
  int lines = 0;
  bool shown_header = false;
  Msg m;
  while (reader->Read(&m)) {
    const int64_t now = clock.MonotonicNs();
    if (lines > 0 && now - last_ns < int64_t{f.period_ms} * 1000000) continue;
    last_ns = now;
    if (!f.json && !shown_header) std::printf("%s\n", header.c_str());
    shown_header = true;
    show(m);
    std::fflush(stdout);
    if (f.count > 0 && ++lines >= f.count) {
      ctx.TryCancel();
      break;
    }
    if (f.count == 0) lines = 1;
  }
  const grpc::Status st = reader->Finish();
  if (guard.interrupted() || (f.count > 0 && lines >= f.count)) return 0;
  return ctl::RpcFailure(
      what, f.server,
      st.ok() ? grpc::Status(grpc::StatusCode::UNAVAILABLE, "the stream ended") : st);
}

int RunRisk(const cli::Args& args) {
  int rc = 0;
  const auto f = ParseWatch(args, "ilotctl risk", rpc::ports::kSafetyMonitor.name, &rc);
  if (!f) return rc;
  auto made = rpc::ChannelFromArgs(cli::Args(args.begin() + 1, args.end()), f->server, "ops");
  if (!made.ok()) return cli::UsageError("ilotctl risk", made.status());
  auto stub = v1::SafetyMonitorService::NewStub(*made);
  grpc::ClientContext ctx;
  ctl::WatchGuard guard(&ctx);
  auto reader = stub->Risk(&ctx, {});
  const std::string header =
      absl::StrFormat("%-8s %8s %-5s %-14s %9s %9s %7s  %s", "SEQ", "OVERRIDE", "STOP", "POINT",
                      "SEP_M", "ALLOW_MPS", "K", "NEAREST");
  return Follow<v1::RiskSample>(
      "ilotctl risk watch", *f, ctx, guard, reader, header, [&](const v1::RiskSample& s) {
        if (f->json) {
          std::printf("%s\n", ctl::Json(s).c_str());
          return;
        }
        // The control point nearest a person, and the highest K.
        const v1::ControlPointRisk* near = nullptr;
        double kmax = 0;
        for (const auto& p : s.points()) {
          kmax = std::max(kmax, p.k());
          if (!near || p.separation_m() < near->separation_m()) near = &p;
        }
        std::printf(
            "%-8llu %8.2f %-5s %-14s %9s %9.2f %7.3f  %s\n",
            static_cast<unsigned long long>(s.header().sequence()), s.speed_override(),
            s.protective_stop() ? "STOP" : "-", near ? near->name().c_str() : "-",
            Metres(near ? near->separation_m() : std::numeric_limits<double>::infinity()).c_str(),
            near ? near->allowed_speed_mps() : 0.0, kmax, near ? near->human_source().c_str() : "");
      });
}

int RunTelemetry(const cli::Args& args) {
  int rc = 0;
  const auto f = ParseWatch(args, "ilotctl telemetry", rpc::ports::kMission.name, &rc);
  if (!f) return rc;
  auto made = rpc::ChannelFromArgs(cli::Args(args.begin() + 1, args.end()), f->server, "ops");
  if (!made.ok()) return cli::UsageError("ilotctl telemetry", made.status());
  auto stub = v1::MissionService::NewStub(*made);
  grpc::ClientContext ctx;
  ctl::WatchGuard guard(&ctx);
  auto reader = stub->Telemetry(&ctx, {});
  const std::string header =
      absl::StrFormat("%-8s %-7s %-10s %4s %-12s %8s %-5s %6s %9s  %s", "SEQ", "MISSION", "STATE",
                      "TASK", "PHASE", "OVERRIDE", "STOP", "PEOPLE", "MIN_SEP_M", "LINKS");
  return Follow<v1::CellTelemetry>(
      "ilotctl telemetry watch", *f, ctx, guard, reader, header, [&](const v1::CellTelemetry& t) {
        if (f->json) {
          std::printf("%s\n", ctl::Json(t).c_str());
          return;
        }
        std::string state = v1::MissionState_Name(t.mission_state());
        if (state.rfind("MISSION_STATE_", 0) == 0) state = state.substr(14);
        std::string links = std::string(t.controller_connected() ? "" : "controller-down ") +
                            (t.safety_connected() ? "" : "safety-down ");
        if (t.protective_stop()) links += "stop:" + t.stop_reason();
        std::printf("%-8llu %-7llu %-10s %4u %-12s %8.2f %-5s %6u %9s  %s\n",
                    static_cast<unsigned long long>(t.header().sequence()),
                    static_cast<unsigned long long>(t.mission_id()), state.c_str(), t.task(),
                    t.phase().c_str(), t.speed_override(), t.protective_stop() ? "STOP" : "-",
                    t.people(), Metres(t.min_separation_m()).c_str(),
                    links.empty() ? "ok" : links.c_str());
      });
}

const cli::Registrar kRisk{"risk", "risk watch: live table of the safety monitor's Risk stream",
                           &RunRisk};
const cli::Registrar kTelemetry{
    "telemetry", "telemetry watch: live table of the mission service's Telemetry", &RunTelemetry};

}  // namespace
}  // namespace ilot
