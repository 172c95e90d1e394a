// safety-monitor: the last authority before the robot. The scenario gives the robot (control
// points, stopping data), the grid, the zones, the sensors to watch and the `safety:` constants.
//   safety-monitor --scenario FILE [--robot FILE] [--grid ox,oy,oz,cell,nx,ny,nz]
//                  [--perception ADDR] [--cspace ADDR] [--planning ADDR] [--controller ADDR]
//                  [--listen 127.0.0.1:50066] [--metrics-listen ADDR]
// --robot: the planning service's robot file (default: the scenario's); --grid: perception's
// grid when it was started with one.
// The other services default to their addresses in the port table (ilot-sim is the controller).
// Source timestamps are compared with this machine's clock: run ilot-sim at --realtime-factor 1.
#include "ilot/rpc/client.h"
#include "ilot/rpc/server.h"
#include "safety_service.h"

int main(int argc, char** argv) {
  ilot::rpc::BlockTerminationSignals();
  namespace ports = ilot::rpc::ports;
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto path = ilot::cli::Flag(args, "--scenario");
  if (!path) {
    std::fprintf(stderr,
                 "usage: safety-monitor --scenario FILE [--robot FILE] [--grid G] [--perception "
                 "ADDR] [--cspace ADDR] [--planning ADDR] [--controller ADDR] [--listen ADDR] "
                 "[--metrics-listen ADDR]\n");
    return 2;
  }
  auto fail = [](const absl::Status& st) {
    std::fprintf(stderr, "safety-monitor: %s\n", std::string(st.message()).c_str());
    return 1;
  };
  auto scenario = ilot::scenario::Scenario::Load(*path);
  if (!scenario.ok()) return fail(scenario.status());
  if (const auto grid = ilot::cli::Flag(args, "--grid")) {
    auto g = ilot::grid::ParseGrid(*grid);
    if (!g.ok()) return ilot::cli::UsageError("safety-monitor", g.status());
    scenario->grid = *g;
  }
  auto planning_robot = scenario->robot;
  if (const auto robot_path = ilot::cli::Flag(args, "--robot")) {
    auto r = ilot::robot::RobotModel::Load(*robot_path);
    if (!r.ok()) return fail(r.status());
    planning_robot = *std::move(r);
  }
  ilot::safetysvc::Endpoints endpoints{
      .perception = ilot::cli::Flag(args, "--perception").value_or(ports::kPerception.listen()),
      .cspace = ilot::cli::Flag(args, "--cspace").value_or(ports::kCSpace.listen()),
      .planning = ilot::cli::Flag(args, "--planning").value_or(ports::kPlanning.listen()),
      .controller = ilot::cli::Flag(args, "--controller").value_or(ports::kSim.listen())};
  const auto options = ilot::rpc::ServerOptions::FromArgs(ports::kSafetyMonitor, args);
  if (!options.status.ok()) return fail(options.status);
  auto registry = std::make_shared<prometheus::Registry>();
  auto service = ilot::safetysvc::SafetyServiceImpl::Create(
      *std::move(scenario), std::move(planning_robot), std::move(endpoints), options.credentials,
      *registry);
  if (!service.ok()) return fail(service.status());
  auto server = ilot::rpc::Server::Start(options, {service->get()}, registry);
  if (!server.ok()) return fail(server.status());
  (*service)->Start();
  const int sig = ilot::rpc::WaitForTerminationSignal();
  ilot::rpc::Log("safety-monitor", "INFO", "signal " + std::to_string(sig) + ": shutting down");
  (*service)->Close();
  (*server)->Shutdown();
  return 0;
}
