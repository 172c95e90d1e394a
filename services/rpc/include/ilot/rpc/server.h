// One way to run every ilot gRPC server: listen address, transport security and caller roles
// (security.h: mutual TLS, bearer tokens, the per-method role table), limits (message size,
// concurrent streams, keepalive), gRPC health checking, server reflection, Prometheus /metrics
// (per-method RPC and authentication counters, optional basic auth), graceful shutdown on
// SIGTERM/SIGINT.
//
//   auto opts = ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kLutJob, args);
//   if (!opts.status.ok()) ...;           // bad flags or unreadable certificates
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
#include "ilot/rpc/security.h"
#include "ilot/util/cli.h"

namespace prometheus {
class Exposer;
}

namespace ilot::rpc {

struct ServerOptions {
  std::string name;                            ///< service name, in logs and metric labels
  std::string listen = "127.0.0.1:0";          ///< gRPC address; port 0 picks a free port
  std::string metrics_listen = "127.0.0.1:0";  ///< Prometheus address; empty disables
  /// `user:password` that /metrics requires (HTTP basic auth); empty: none.
  std::string metrics_basic_auth;
  /// Largest request message accepted (RESOURCE_EXHAUSTED beyond); size it to the largest real
  /// message of the service.
  int max_receive_message_bytes = 4 << 20;
  /// Concurrent streams per client connection.
  int max_concurrent_streams = 64;
  /// This process's identity (TLS files, tokens); also makes its client channels.
  std::shared_ptr<const Credentials> credentials;
  /// FromArgs's verdict on the flags and credential files; Start fails with it.
  absl::Status status;
  /// Reads --listen and --metrics-listen (defaults and name from the service's entry of the port
  /// table, ports.h), --metrics-auth FILE (one line `user:password`) and the security flags
  /// (Security::FromArgs, with the service's name as the identity in --tls-dir).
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
  /// Health status of the server ("") and of each of its services ("ilot.v1.CSpaceService").
  void SetServing(bool serving);
  /// Full names of the services served.
  [[nodiscard]] const std::vector<std::string>& service_names() const { return service_names_; }
  /// Stops accepting calls, lets running calls finish until `grace`, then cancels them.
  void Shutdown(std::chrono::milliseconds grace = std::chrono::milliseconds(2000));

 private:
  Server() = default;
  ServerOptions options_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  std::vector<std::string> service_names_;
  int port_ = 0;
  int metrics_port_ = 0;
  bool shut_down_ = false;
};

/// Takes SIGTERM/SIGINT from here on (call first in main, before any thread starts): until
/// WaitForTerminationSignal() is called, a signal ends the process at once (exit 128 + signal),
/// so a start-up that blocks can be stopped; after, the first signal returns from it and a
/// second ends the process.
void BlockTerminationSignals();
/// Waits for SIGTERM or SIGINT; returns the signal number.
int WaitForTerminationSignal();

/// Logs one line on stderr: "<time> <service> <level> <message>".
void Log(const std::string& service, const char* level, const std::string& message);

}  // namespace ilot::rpc
