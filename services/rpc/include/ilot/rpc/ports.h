// The one table of ilot's default ports (README.md "Ports" shows the same table). Every service's
// main.cc takes its --listen and --metrics-listen defaults from here; ilotctl finds a service by
// name with it (`--server planning`). Defaults bind loopback only.
//   auto opts = ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kPlanning, args);
//   std::string a = ilot::rpc::ports::kLutJob.listen();   // "127.0.0.1:50061"
#pragma once
#include <array>
#include <optional>
#include <string>
#include <string_view>

namespace ilot::rpc {

struct ServicePorts {
  std::string_view name;  ///< the service's name: logs, metric labels, ilotctl --server NAME
  int grpc = 0;           ///< default gRPC port (--listen 127.0.0.1:<grpc>)
  int metrics = 0;  ///< default Prometheus /metrics port (--metrics-listen 127.0.0.1:<metrics>)

  [[nodiscard]] std::string listen() const { return "127.0.0.1:" + std::to_string(grpc); }
  [[nodiscard]] std::string metrics_listen() const {
    return "127.0.0.1:" + std::to_string(metrics);
  }
};

namespace ports {
inline constexpr ServicePorts kLutJob{"lut-job", 50061, 9461};
inline constexpr ServicePorts kCSpace{"cspace", 50062, 9462};
inline constexpr ServicePorts kPlanning{"planning", 50063, 9463};
inline constexpr ServicePorts kSim{"ilot-sim", 50064, 9464};
inline constexpr ServicePorts kPerception{"perception", 50065, 9465};
inline constexpr ServicePorts kSafetyMonitor{"safety-monitor", 50066, 9466};
inline constexpr ServicePorts kMission{"mission", 50067, 9467};
inline constexpr std::array kAll{kLutJob,     kCSpace,        kPlanning, kSim,
                                 kPerception, kSafetyMonitor, kMission};

/// True when no two entries share a name or a port (gRPC or metrics).
constexpr bool AllDistinct() {
  std::array<int, 2 * kAll.size()> port{};
  for (size_t i = 0; i < kAll.size(); ++i) {
    port[2 * i] = kAll[i].grpc;
    port[2 * i + 1] = kAll[i].metrics;
    for (size_t j = 0; j < i; ++j) {
      if (kAll[i].name == kAll[j].name) return false;
    }
  }
  for (size_t i = 0; i < port.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (port[i] == port[j]) return false;
    }
  }
  return true;
}
static_assert(AllDistinct(), "every service needs its own gRPC and metrics ports");

/// The entry of the service called `name` ("lut-job", "cspace", ...), if any.
constexpr std::optional<ServicePorts> Find(std::string_view name) {
  for (const auto& s : kAll) {
    if (s.name == name) return s;
  }
  return std::nullopt;
}

/// `server` as an address: a service name from the table becomes its default address; anything
/// else is returned as given.
inline std::string ResolveAddress(const std::string& server) {
  if (const auto s = Find(server)) return s->listen();
  return server;
}
}  // namespace ports

}  // namespace ilot::rpc
