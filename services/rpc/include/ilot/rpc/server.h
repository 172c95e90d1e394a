// One way to run every ilot gRPC server: listen address, gRPC health checking, server
// reflection, Prometheus /metrics (per-method RPC counters from an interceptor), graceful
// shutdown on SIGTERM/SIGINT.
//
//   auto opts = ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kLutJob, args);
//   auto server = ilot::rpc::Server::Start(opts, {&service});
//   ilot::rpc::WaitForTerminationSignal();   // blocks
//   (*server)->Shutdown();
#pragma once
#include <grpcpp/grpcpp.h>
#include <prometheus/registry.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/cli.h"

namespace prometheus {
class Exposer;
}

namespace ilot::rpc {

struct ServerOptions {
  std::string name;                            ///< service name, in logs and metric labels
  std::string listen = "127.0.0.1:0";          ///< gRPC address; port 0 picks a free port
  std::string metrics_listen = "127.0.0.1:0";  ///< Prometheus address; empty disables
  /// Reads --listen and --metrics-listen from a command line; the defaults and the name come
  /// from the service's entry of the port table (ports.h).
  static ServerOptions FromArgs(const ServicePorts& service, const cli::Args& args);
};

class Server {
 public:
  /// Starts serving `services` (not owned; they must outlive the server). A port already in use
  /// is an error naming the address (SO_REUSEPORT is off: two servers never share a port).
  static absl::StatusOr<std::unique_ptr<Server>> Start(
      const ServerOptions& options, const std::vector<grpc::Service*>& services,
      std::shared_ptr<prometheus::Registry> registry = nullptr);
  ~Server();
  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] int metrics_port() const { return metrics_port_; }
  [[nodiscard]] std::string address() const;
  [[nodiscard]] prometheus::Registry& registry() { return *registry_; }
  /// Stops accepting calls, lets running calls finish until `grace`, then cancels them.
  void Shutdown(std::chrono::milliseconds grace = std::chrono::milliseconds(2000));

 private:
  Server() = default;
  ServerOptions options_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
  int metrics_port_ = 0;
  bool shut_down_ = false;
};

/// Blocks SIGTERM/SIGINT in the calling thread (call first in main, before any thread starts),
/// so that WaitForTerminationSignal() can receive them.
void BlockTerminationSignals();
/// Waits for SIGTERM or SIGINT; returns the signal number.
int WaitForTerminationSignal();

/// Logs one line on stderr: "<time> <service> <level> <message>".
void Log(const std::string& service, const char* level, const std::string& message);

}  // namespace ilot::rpc
