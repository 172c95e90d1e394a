// ilot-sim: the kinematic cell simulator as sensor drivers and robot controller.
//   ilot-sim --scenario FILE [--seed N] [--realtime-factor F] [--listen 127.0.0.1:50064]
//            [--metrics-listen ADDR]
// --seed replaces the scenario's seed (sensor noise, wandering people); F simulated seconds
// pass per wall-clock second (default 1).
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "ilot/rpc/server.h"
#include "sim_service.h"

int main(int argc, char** argv) {
  ilot::rpc::BlockTerminationSignals();
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto path = ilot::cli::Flag(args, "--scenario");
  const auto seed = ilot::cli::Flag(args, "--seed");
  char* end = nullptr;
  const std::string rtf = ilot::cli::FlagOr(args, "--realtime-factor", "1");
  const double factor = std::strtod(rtf.c_str(), &end);
  if (!path || *end != '\0' || !std::isfinite(factor) || factor <= 0 ||
      (seed && seed->find_first_not_of("0123456789") != std::string::npos)) {
    std::fprintf(
        stderr,
        "usage: ilot-sim --scenario FILE [--seed N>=0] [--realtime-factor F>0] [--listen ADDR]\n");
    return 2;
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "ilot-sim: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  std::ifstream in(*path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) return fail(absl::NotFoundError("cannot read scenario " + *path));
  std::string yaml = text.str();
  if (seed) {  // the seed feeds every derived seed at parse time, so re-parse with it
    try {
      YAML::Node root = YAML::Load(yaml);
      root["seed"] = std::stoull(*seed);
      yaml = YAML::Dump(root);
    } catch (const std::exception& e) {
      return fail(absl::InvalidArgumentError(std::string("scenario ") + *path + ": " + e.what()));
    }
  }
  auto scenario = ilot::scenario::Scenario::Parse(yaml, *path);
  if (!scenario.ok()) return fail(scenario.status());
  auto sim = ilot::scenario::CellSimulator::Create(*scenario);
  if (!sim.ok()) return fail(sim.status());
  auto registry = std::make_shared<prometheus::Registry>();
  auto service = ilot::simsvc::SimServiceImpl::Create(*std::move(sim), factor, *registry);
  if (!service.ok()) return fail(service.status());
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
