// ilot-sim: the kinematic cell simulator as sensor drivers and robot controller.
//   ilot-sim --scenario FILE [--seed N] [--realtime-factor F] [--supervisor-deadline-ms N]
//            [--listen 127.0.0.1:50064] [--metrics-listen ADDR]
// --seed replaces the scenario's seed (sensor noise, wandering people); F simulated seconds
// pass per wall-clock second (default 1). The robot is held until its supervisor's first
// controller command and whenever none came for --supervisor-deadline-ms wall-clock ms (default
// 100; proto/ilot/v1/controller.proto); 0 disables supervision: for standalone demos and tests
// only, never beside people.
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <optional>

#include "ilot/rpc/server.h"
#include "ilot/util/large_buffers.h"
#include "ilot/util/text_file.h"
#include "ilot/util/yaml_reader.h"
#include "sim_service.h"

int main(int argc, char** argv) {
  ilot::util::KeepLargeBuffers();  // megabyte frames at sensor rate: no page faults per frame
  ilot::rpc::BlockTerminationSignals();
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto path = ilot::cli::Flag(args, "--scenario");
  if (!path) {
    std::fprintf(
        stderr,
        "usage: ilot-sim --scenario FILE [--seed N>=0] [--realtime-factor F>0]\n"
        "                [--render-threads N (1..16, default 2: the sensors of one instant "
        "in parallel)]\n"
        "                [--supervisor-deadline-ms N (0 = unsupervised, or 1..60000; default "
        "100)] [--listen ADDR]\n");
    return 2;
  }
  const absl::StatusOr<double> factor = ilot::cli::FlagDouble(args, "--realtime-factor", 1.0);
  if (!factor.ok()) return ilot::cli::UsageError("ilot-sim", factor.status());
  if (!(*factor > 0)) {
    return ilot::cli::UsageError("ilot-sim",
                                 absl::InvalidArgumentError("--realtime-factor: must be > 0"));
  }
  ilot::simsvc::SimServiceOptions options;
  options.realtime_factor = *factor;
  if (const auto d = ilot::cli::Flag(args, "--supervisor-deadline-ms")) {
    const absl::StatusOr<int64_t> ms =
        ilot::cli::ParseInt(*d, "--supervisor-deadline-ms", 0,
                            ilot::simsvc::SimServiceOptions::kMaxSupervisorDeadlineNs / 1'000'000);
    if (!ms.ok()) return ilot::cli::UsageError("ilot-sim", ms.status());
    options.supervisor_deadline_ns = *ms * 1'000'000;
  }
  std::optional<int64_t> seed;
  if (const auto s = ilot::cli::Flag(args, "--seed")) {
    const absl::StatusOr<int64_t> n = ilot::cli::ParseInt(*s, "--seed", 0, INT32_MAX);
    if (!n.ok()) return ilot::cli::UsageError("ilot-sim", n.status());
    seed = *n;
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "ilot-sim: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  absl::StatusOr<std::string> text = ilot::util::ReadTextFile(*path);
  if (!text.ok()) return fail(text.status());
  std::string yaml = *std::move(text);
  if (seed) {  // the seed feeds every derived seed at parse time, so re-parse with it
    absl::StatusOr<YAML::Node> root = ilot::util::ParseYamlMap(yaml, *path);
    if (!root.ok()) return fail(root.status());
    (*root)["seed"] = *seed;
    yaml = YAML::Dump(*root);
  }
  auto scenario = ilot::scenario::Scenario::Parse(yaml, *path);
  if (!scenario.ok()) return fail(scenario.status());
  const absl::StatusOr<int> render_threads = ilot::cli::FlagInt(args, "--render-threads", 2, 1, 16);
  if (!render_threads.ok()) return ilot::cli::UsageError("ilot-sim", render_threads.status());
  auto sim = ilot::scenario::CellSimulator::Create(*scenario, {.render_threads = *render_threads});
  if (!sim.ok()) return fail(sim.status());
  auto registry = std::make_shared<prometheus::Registry>();
  auto service = ilot::simsvc::SimServiceImpl::Create(*std::move(sim), options, *registry);
  if (!service.ok()) return fail(service.status());
  if (options.supervisor_deadline_ns == 0) {
    ilot::rpc::Log("ilot-sim", "WARN",
                   "--supervisor-deadline-ms 0: the robot moves with no supervisor (standalone "
                   "demos and tests only)");
  }
  auto server =
      ilot::rpc::Server::Start(ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kSim, args),
                               {service->get(), &(*service)->controller()}, registry);
  if (!server.ok()) return fail(server.status());
  (*service)->Start();
  const int sig = ilot::rpc::WaitForTerminationSignal();
  ilot::rpc::Log("ilot-sim", "INFO", "signal " + std::to_string(sig) + ": shutting down");
  (*service)->Close();
  (*server)->Shutdown();
  return 0;
}
