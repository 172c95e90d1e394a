// mission: the MES-facing mission service of one cell (mission.proto). Stations and the robot's
// joints come from the scenario; the planning joints from --robot (planning's robot file).
//   mission --scenario FILE [--robot FILE] [--db FILE] [--part NAME] [--tolerance RAD]
//           [--dwell-s S] [--move-timeout-s S] [--planning ADDR] [--controller ADDR]
//           [--cspace ADDR] [--safety ADDR] [--perception ADDR] [--listen 127.0.0.1:50067]
//           [--submit-rate-per-s R] [--submit-burst N]
// --db defaults to mission.db in the working directory; --part: the cspace part switched on at
// each grasp and off at each release (none by default). Peers default to the port table.
// --submit-rate-per-s / --submit-burst: each caller's Submit token bucket (default 2/s, burst 20).
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "ilot/rpc/server.h"
#include "mission_service.h"

int main(int argc, char** argv) {
  ilot::rpc::BlockTerminationSignals();
  namespace ports = ilot::rpc::ports;
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto path = ilot::cli::Flag(args, "--scenario");
  if (!path) {
    std::fprintf(stderr,
                 "usage: mission --scenario FILE [--robot FILE] [--db FILE] [--part NAME] "
                 "[--tolerance RAD] [--dwell-s S] [--move-timeout-s S] [--planning ADDR] "
                 "[--controller ADDR] [--cspace ADDR] [--safety ADDR] [--perception ADDR] "
                 "[--submit-rate-per-s R] [--submit-burst N] [--listen ADDR] [--metrics-listen "
                 "ADDR]\n  %s\n",
                 ilot::rpc::Security::Usage());
    return 2;
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "mission: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  ilot::mission::ExecutorConfig config;
  for (auto [flag, value] : {std::pair{"--tolerance", &config.tolerance},
                             {"--dwell-s", &config.dwell_s},
                             {"--move-timeout-s", &config.move_timeout_s}}) {
    auto v = ilot::cli::FlagDouble(args, flag, *value);
    if (!v.ok()) return ilot::cli::UsageError("mission", v.status());
    if (*v < 0 || (*v == 0 && std::string(flag) != "--dwell-s")) {
      return ilot::cli::UsageError(
          "mission", absl::InvalidArgumentError(std::string(flag) + ": must be positive"));
    }
    *value = *v;
  }
  config.part = ilot::cli::FlagOr(args, "--part", "");
  ilot::util::RateLimitConfig submit_limit;
  for (auto [flag, value] : {std::pair{"--submit-rate-per-s", &submit_limit.rate_per_s},
                             {"--submit-burst", &submit_limit.burst}}) {
    auto v = ilot::cli::FlagDouble(args, flag, *value);
    if (!v.ok()) return ilot::cli::UsageError("mission", v.status());
    *value = *v;
  }
  if (auto st = submit_limit.Validate(); !st.ok()) {  // names the field: say which flag
    const bool rate = absl::StartsWith(st.message(), "rate_per_s");
    return ilot::cli::UsageError("mission", absl::InvalidArgumentError(absl::StrCat(
                                                rate ? "--submit-rate-per-s" : "--submit-burst",
                                                st.message().substr(st.message().find(':')))));
  }
  auto scenario = ilot::scenario::Scenario::Load(*path);
  if (!scenario.ok()) return fail(scenario.status());
  auto planning_robot = scenario->robot;
  if (const auto robot_path = ilot::cli::Flag(args, "--robot")) {
    auto r = ilot::robot::RobotModel::Load(*robot_path);
    if (!r.ok()) return fail(r.status());
    planning_robot = *std::move(r);
  }
  ilot::missionsvc::Endpoints endpoints{
      .planning = ilot::cli::FlagOr(args, "--planning", ports::kPlanning.listen()),
      .controller = ilot::cli::FlagOr(args, "--controller", ports::kSim.listen()),
      .cspace = ilot::cli::FlagOr(args, "--cspace", ports::kCSpace.listen()),
      .safety = ilot::cli::FlagOr(args, "--safety", ports::kSafetyMonitor.listen()),
      .perception = ilot::cli::FlagOr(args, "--perception", ports::kPerception.listen())};
  const auto options = ilot::rpc::ServerOptions::FromArgs(ports::kMission, args);
  if (!options.status.ok()) return fail(options.status);
  auto registry = std::make_shared<prometheus::Registry>();
  auto service = ilot::missionsvc::MissionServiceImpl::Create(
      *std::move(scenario), planning_robot, ilot::cli::FlagOr(args, "--db", "mission.db"),
      std::move(endpoints), std::move(config), options.credentials, *registry);
  if (!service.ok()) return fail(service.status());
  (*service)->SetSubmitRateLimit(submit_limit);
  auto server = ilot::rpc::Server::Start(options, {service->get()}, registry);
  if (!server.ok()) return fail(server.status());
  (*service)->Start();
  const int sig = ilot::rpc::WaitForTerminationSignal();
  ilot::rpc::Log("mission", "INFO", "signal " + std::to_string(sig) + ": shutting down");
  (*service)->Close();
  (*server)->Shutdown();
  return 0;
}
