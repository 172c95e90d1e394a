// The launcher's processes: each service of the cell as a child process on loopback with mutual
// TLS, started in order and waited for (gRPC health SERVING), then supervised: a child that ends
// while the cell runs is logged and started again with the same command line (same ports, so its
// peers reconnect), at most kMaxRestarts times. Stop() ends them in reverse order (SIGTERM, then
// SIGKILL after a grace period).
//   Cell cell(bin_dir, run_dir, certs_dir, /*free_ports=*/false, log);
//   auto lut_job = cell.Start("lut-job", "lut-job", {"--cache", "out/luts"});
//   cell.Supervise();  ...  cell.Stop();
#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "grpcpp/grpcpp.h"
#include "ilot/rpc/security.h"
#include "ilot/util/subprocess.h"

namespace ilot::launcher {

struct Process {
  std::string name;
  std::vector<std::string> argv;
  int port = 0, metrics = 0;
  util::Subprocess proc;
  int restarts = 0;
  [[nodiscard]] std::string address() const { return "127.0.0.1:" + std::to_string(port); }
  std::string err_path;  // its stderr log (set by Cell)
};

class Cell {
 public:
  static constexpr int kMaxRestarts = 5;
  /// `log(line)` receives the launcher's messages (restarts, stops).
  Cell(std::string bin_dir, std::string run_dir, std::string certs_dir, bool free_ports,
       std::function<void(const std::string&)> log);
  ~Cell();

  /// Loads the ops credentials of certs_dir (mutual TLS for every channel of the launcher).
  absl::Status LoadCredentials();
  /// Starts `binary` of bin_dir as service `name` with `args` plus --listen, --metrics-listen
  /// (the port table's, or free ones) and --tls-dir; waits until it is SERVING (or fails with
  /// the tail of its stderr).
  absl::StatusOr<const Process*> Start(const std::string& name, const std::string& binary,
                                       std::vector<std::string> args);
  /// The address `name` will listen on when started: its ports chosen now (the port table's,
  /// or free ones), so that its peers can be started first.
  absl::StatusOr<std::string> Reserve(const std::string& name);
  /// Sends `sig` to service `name` (the supervisor then restarts it as after a crash). False
  /// when there is no such running service.
  bool Signal(const std::string& name, int sig);
  /// A channel to `address` as ops.
  [[nodiscard]] std::shared_ptr<grpc::Channel> Channel(const std::string& address) const;
  /// Starts the supervision thread (restarts).
  void Supervise();
  /// Ends every process, newest first. Idempotent.
  void Stop();
  /// Restarts so far, per service: "name xN" entries.
  [[nodiscard]] std::vector<std::string> RestartLog() const;
  /// While stopping, exits of children are not restarts (a Ctrl-C reaches them too).
  void SetStopping() { stopping_ = true; }

 private:
  absl::Status Spawn(Process& p);
  bool WaitServing(Process& p, int timeout_s);
  std::string bin_, run_, certs_;
  bool free_ports_;
  std::function<void(const std::string&)> log_;
  std::shared_ptr<const rpc::Credentials> ops_;
  mutable std::mutex mu_;
  std::vector<std::unique_ptr<Process>> procs_;  // mu_
  std::vector<std::unique_ptr<Process>> reserved_;
  std::vector<std::string> restart_log_;  // mu_
  std::atomic<bool> stopping_{false};
  std::jthread supervisor_;
};

/// The tail (up to `bytes`) of the file at `path`, "" when unreadable.
std::string Tail(const std::string& path, std::size_t bytes = 1500);

}  // namespace ilot::launcher
