// planning: replans on every C-space update from the cspace service and streams trajectories.
//   planning --robot FILE --cspace ADDR [--perception ADDR] [--lut-hash HEX] [--delta 2]
//            [--kh 1.5] [--listen 127.0.0.1:50063]
// --perception: follow that perception service's grid for the exact checks of starts and goals in
// C-obstacle cells (planning_service.h); without it they are refused or approached. `ilot up` and
// the deployments give it.
#include "ilot/rpc/client.h"
#include "ilot/rpc/server.h"
#include "planning_service.h"

int main(int argc, char** argv) {
  ilot::rpc::BlockTerminationSignals();
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto robot_path = ilot::cli::Flag(args, "--robot");
  const auto cspace = ilot::cli::Flag(args, "--cspace");
  if (!robot_path || !cspace) {
    std::fprintf(stderr,
                 "usage: planning --robot FILE --cspace ADDR [--perception ADDR] [--lut-hash HEX]\n"
                 "                [--delta CELLS] [--kh K] [--listen ADDR]\n"
                 "                %s\n",
                 ilot::rpc::Security::Usage());
    return 2;
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "planning: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  const absl::StatusOr<double> delta = ilot::cli::FlagDouble(args, "--delta", 2.0);
  if (!delta.ok()) return ilot::cli::UsageError("planning", delta.status());
  const absl::StatusOr<double> k_h = ilot::cli::FlagDouble(args, "--kh", 1.5);
  if (!k_h.ok()) return ilot::cli::UsageError("planning", k_h.status());
  const std::string lut_hash = ilot::cli::FlagOr(args, "--lut-hash", "");
  if (!lut_hash.empty() &&
      (lut_hash.size() != 64 ||
       lut_hash.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)) {
    return ilot::cli::UsageError("planning",
                                 absl::InvalidArgumentError("--lut-hash: expects 64 hex digits"));
  }
  auto robot = ilot::robot::RobotModel::Load(*robot_path);
  if (!robot.ok()) return fail(robot.status());
  ilot::replan::ReplanOptions options;
  options.delta = *delta;
  options.k_h = static_cast<float>(*k_h);
  auto replanner = ilot::replan::Replanner::Create(*robot, options);
  if (!replanner.ok()) return fail(replanner.status());
  const auto options_rpc = ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kPlanning, args);
  if (!options_rpc.status.ok()) return fail(options_rpc.status);
  auto registry = std::make_shared<prometheus::Registry>();
  ilot::planningsvc::PlanningServiceImpl service(*std::move(robot), *std::move(replanner), *cspace,
                                                 options_rpc.credentials, *registry,
                                                 ilot::util::RealClock::Instance(), lut_hash);
  auto server = ilot::rpc::Server::Start(options_rpc, {&service}, registry);
  if (!server.ok()) return fail(server.status());
  if (const auto perception = ilot::cli::Flag(args, "--perception")) {
    service.FollowGrid(ilot::rpc::MakeChannel(*perception, *options_rpc.credentials), *perception);
  }
  service.SetHealthListener([s = server->get()](bool serving) { s->SetServing(serving); });
  ilot::rpc::WaitForTerminationSignal();
  service.Close();
  (*server)->Shutdown();
  return 0;
}
