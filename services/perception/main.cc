// perception: the semantic occupancy grid of a cell as a service. The scenario gives the grid,
// the sensors' intrinsics and extrinsics and the background; frames arrive over gRPC (Ingest).
// The grid is axis-aligned in the robot base frame (the LUT's frame); --grid overrides the
// scenario's (origin in the base frame, e.g. a LUT's coarser grid).
//   perception --scenario FILE [--grid ox,oy,oz,cell,nx,ny,nz] [--listen 127.0.0.1:50065]
//              [--metrics-listen ADDR]
#include "ilot/rpc/server.h"
#include "ilot/scenario/perception_rig.h"
#include "perception_service.h"

int main(int argc, char** argv) {
  ilot::rpc::BlockTerminationSignals();
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto path = ilot::cli::Flag(args, "--scenario");
  if (!path) {
    std::fprintf(
        stderr,
        "usage: perception --scenario FILE [--grid ox,oy,oz,cell,nx,ny,nz] [--listen ADDR] "
        "[--metrics-listen ADDR]\n");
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
  auto rig = ilot::scenario::PerceptionRig::Create(*scenario);
  if (!rig.ok()) return fail(rig.status());
  auto registry = std::make_shared<prometheus::Registry>();
  ilot::perceptionsvc::PerceptionServiceImpl service(*std::move(scenario), *std::move(rig),
                                                     *registry);
  auto server = ilot::rpc::Server::Start(
      ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kPerception, args), {&service},
      registry);
  if (!server.ok()) return fail(server.status());
  const int sig = ilot::rpc::WaitForTerminationSignal();
  ilot::rpc::Log("perception", "INFO", "signal " + std::to_string(sig) + ": shutting down");
  service.Close();
  (*server)->Shutdown();
  return 0;
}
