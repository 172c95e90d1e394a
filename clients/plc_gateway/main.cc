// ilot-plc-gateway: a Modbus TCP server through which a PLC orders missions from the cell and
// reads its state (clients/plc_gateway/README.md: the register map).
//   ilot-plc-gateway --scenario FILE [--listen-modbus 127.0.0.1:1502] [--mission ADDR]
//                    [--unit-id 1] [--gateway-id plc-gateway] --tls-dir DIR [--identity plc]
#include <arpa/inet.h>
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <thread>

#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/scenario/scenario.h"
#include "plc_gateway.h"

namespace {

constexpr char kProgram[] = "ilot-plc-gateway";

absl::Status ParseListen(const std::string& text, ilot::plc::GatewayOptions* o) {
  const auto colon = text.rfind(':');
  in_addr a{};
  if (colon == std::string::npos || ::inet_pton(AF_INET, text.substr(0, colon).c_str(), &a) != 1) {
    return absl::InvalidArgumentError("--listen-modbus: '" + text +
                                      "' is not IPV4ADDRESS:PORT (e.g. 127.0.0.1:1502)");
  }
  auto port = ilot::cli::ParseInt(text.substr(colon + 1), "--listen-modbus port", 0, 65535);
  if (!port.ok()) return port.status();
  o->host = text.substr(0, colon);
  o->port = static_cast<int>(*port);
  return absl::OkStatus();
}

}  // namespace

int main(int argc, char** argv) {
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto scenario_path = ilot::cli::Flag(args, "--scenario");
  if (!scenario_path) {
    std::fprintf(stderr,
                 "usage: %s --scenario FILE [--listen-modbus 127.0.0.1:1502] [--mission ADDR] "
                 "[--unit-id 1] [--gateway-id ID] --tls-dir DIR [--identity plc] | --insecure\n",
                 kProgram);
    return 2;
  }
  ilot::plc::GatewayOptions options;
  if (auto st = ParseListen(ilot::cli::FlagOr(args, "--listen-modbus", "127.0.0.1:1502"), &options);
      !st.ok()) {
    return ilot::cli::UsageError(kProgram, st);
  }
  auto unit = ilot::cli::FlagInt(args, "--unit-id", 1, 0, 255);
  if (!unit.ok()) return ilot::cli::UsageError(kProgram, unit.status());
  options.unit_id = *unit;
  options.gateway_id = ilot::cli::FlagOr(args, "--gateway-id", "plc-gateway");
  if (options.gateway_id.empty() || options.gateway_id.size() > 64 ||
      options.gateway_id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                           "0123456789-_.") != std::string::npos) {
    return ilot::cli::UsageError(
        kProgram, absl::InvalidArgumentError("--gateway-id: 1 to 64 of [A-Za-z0-9._-]"));
  }
  auto scenario = ilot::scenario::Scenario::Load(*scenario_path);
  if (!scenario.ok()) {
    std::fprintf(stderr, "%s: %s\n", kProgram, std::string(scenario.status().message()).c_str());
    return 1;
  }
  for (const auto& s : scenario->stations) options.stations.push_back(s.name);
  if (options.stations.empty()) {
    std::fprintf(stderr, "%s: %s has no stations: nothing to request\n", kProgram,
                 scenario_path->c_str());
    return 1;
  }
  const std::string mission = ilot::rpc::ports::ResolveAddress(
      ilot::cli::FlagOr(args, "--mission", ilot::rpc::ports::kMission.listen()));
  auto channel = ilot::rpc::ChannelFromArgs(args, mission, "plc");
  if (!channel.ok()) return ilot::cli::UsageError(kProgram, channel.status());

  // SIGINT / SIGTERM end the serving loop (blocked here, so every thread inherits the mask).
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  ilot::plc::PlcGateway gateway(options, *channel, ilot::util::RealClock::Instance());
  if (auto st = gateway.Listen(); !st.ok()) {
    std::fprintf(stderr, "%s: %s\n", kProgram, std::string(st.message()).c_str());
    return 1;
  }
  std::stop_source stop;
  std::atomic<bool> done{false};
  std::thread serve([&] {
    gateway.Run(stop.get_token());
    done = true;
  });
  const timespec poll{0, 200'000'000};
  while (!done) {
    const int sig = sigtimedwait(&signals, nullptr, &poll);
    if (sig > 0) {
      std::fprintf(stderr, "plc-gateway: signal %d: shutting down\n", sig);
      stop.request_stop();
      break;
    }
  }
  serve.join();
  return 0;
}
