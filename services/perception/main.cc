// perception: the semantic occupancy grid of a cell as a service. The scenario gives the grid,
// the sensors' intrinsics and extrinsics and the background; frames arrive over gRPC (Ingest).
// The grid is axis-aligned in the robot base frame (the LUT's frame); --grid overrides the
// scenario's (origin in the base frame, e.g. a LUT's coarser grid). --sim ADDR makes perception
// subscribe to that ilot-sim's Sensors stream itself (as its own identity, over the same
// transport security as its server) and ingest it like an Ingest stream, reconnecting with a
// backoff while the simulator is down or restarts; Ingest stays open beside it.
// Inputs whose source time is more than --max-clock-skew-s (default 2) seconds ahead of this
// machine's clock, or more than --max-input-age-s (default 60) behind it, are refused (reason
// clock_skew); both in (0, 3600].
//   perception --scenario FILE [--grid ox,oy,oz,cell,nx,ny,nz] [--sim ADDR]
//              [--max-clock-skew-s 2] [--max-input-age-s 60]
//              [--listen 127.0.0.1:50065] [--metrics-listen ADDR]
#include <tuple>

#include "ilot/rpc/client.h"
#include "ilot/rpc/server.h"
#include "ilot/scenario/perception_rig.h"
#include "ilot/util/large_buffers.h"
#include "perception_service.h"

int main(int argc, char** argv) {
  ilot::util::KeepLargeBuffers();  // megabyte frames at sensor rate: no page faults per frame
  ilot::rpc::BlockTerminationSignals();
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto path = ilot::cli::Flag(args, "--scenario");
  if (!path) {
    std::fprintf(
        stderr,
        "usage: perception --scenario FILE [--grid ox,oy,oz,cell,nx,ny,nz] [--sim ADDR] "
        "[--max-clock-skew-s S] [--max-input-age-s S] [--listen ADDR] [--metrics-listen ADDR]\n");
    return 2;
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "perception: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  auto scenario = ilot::scenario::Scenario::Load(*path);
  if (!scenario.ok()) return fail(scenario.status());
  if (const auto grid = ilot::cli::Flag(args, "--grid")) {
    auto g = ilot::grid::ParseGrid(*grid);
    if (!g.ok()) return ilot::cli::UsageError("perception", g.status());
    scenario->grid = *g;
  }
  ilot::perceptionsvc::PerceptionOptions perception_options;
  for (const auto& [flag, fallback, out] :
       {std::tuple{"--max-clock-skew-s", 2.0, &perception_options.max_clock_skew_ns},
        std::tuple{"--max-input-age-s", 60.0, &perception_options.max_input_age_ns}}) {
    const absl::StatusOr<double> s = ilot::cli::FlagDouble(args, flag, fallback);
    if (!s.ok()) return ilot::cli::UsageError("perception", s.status());
    if (!(*s > 0 && *s <= 3600)) {
      return ilot::cli::UsageError(
          "perception", absl::InvalidArgumentError(std::string(flag) + ": must be in (0, 3600]"));
    }
    *out = static_cast<std::int64_t>(*s * 1e9);
  }
  auto rig = ilot::scenario::PerceptionRig::Create(*scenario);
  if (!rig.ok()) return fail(rig.status());
  const std::optional<std::string> sim = ilot::cli::Flag(args, "--sim");
  if (sim && sim->empty()) {
    return ilot::cli::UsageError("perception",
                                 absl::InvalidArgumentError("--sim: expects an address HOST:PORT"));
  }
  const auto options = ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kPerception, args);
  if (!options.status.ok()) return fail(options.status);
  auto registry = std::make_shared<prometheus::Registry>();
  ilot::perceptionsvc::PerceptionServiceImpl service(*std::move(scenario), *std::move(rig),
                                                     *registry, ilot::util::RealClock::Instance(),
                                                     perception_options);
  auto server = ilot::rpc::Server::Start(options, {&service}, registry);
  if (!server.ok()) return fail(server.status());
  if (sim) service.FollowSensors(ilot::rpc::MakeChannel(*sim, *options.credentials), *sim);
  const int sig = ilot::rpc::WaitForTerminationSignal();
  ilot::rpc::Log("perception", "INFO", "signal " + std::to_string(sig) + ": shutting down");
  service.Close();
  (*server)->Shutdown();
  return 0;
}
