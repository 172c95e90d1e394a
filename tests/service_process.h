// Test helper: runs an ilot service binary as a real process on loopback and stops it. Start()
// picks two free loopback ports (bind to port 0), passes them as --listen / --metrics-listen and
// waits until the service answers grpc.health.v1 Check with SERVING.
//   ServiceProcess svc("build/bin/lut-job", {"--cache", dir});
//   ASSERT_TRUE(svc.Start()); auto ch = ilot::testing::Channel(svc.address());   // as ops
// Every service runs with mutual TLS from the test run's development certificates (CTest
// fixture `dev_certs`: scripts/dev_certs.sh into <build>/test-certs) unless its arguments say
// --insecure; Channel() connects as a given identity ("ops", "planning", "mes", ...).
#pragma once
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/rpc/client.h"
#include "ilot/util/subprocess.h"

namespace ilot::testing {

/// The test run's development CA and certificates.
inline std::string TlsDir() { return ILOT_TEST_TLS_DIR; }

/// Credentials of `identity` from TlsDir() (or plaintext loopback with `insecure`).
inline std::shared_ptr<const rpc::Credentials> Credentials(const std::string& identity = "ops",
                                                           bool insecure = false) {
  rpc::Security s;
  s.insecure = insecure;
  if (!insecure) {
    s.ca_path = TlsDir() + "/ca.pem";
    s.cert_path = TlsDir() + "/" + identity + ".pem";
    s.key_path = TlsDir() + "/" + identity + ".key";
  }
  auto c = rpc::Credentials::Load(s);
  if (!c.ok()) {
    std::fprintf(stderr, "testing::Credentials: %s\n", std::string(c.status().message()).c_str());
    std::abort();
  }
  return *c;
}

/// A channel to `address` as `identity` (mutual TLS).
inline std::shared_ptr<grpc::Channel> Channel(const std::string& address,
                                              const std::string& identity = "ops") {
  return rpc::MakeChannel(address, *Credentials(identity));
}

/// A fresh empty directory <tmp>/ilot_<name>_<pid> (whatever was there is removed).
inline std::string FreshTempDir(const std::string& name) {
  const auto d =
      std::filesystem::temp_directory_path() / ("ilot_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

/// Two distinct loopback ports that were free a moment ago (both bound at once, then released).
inline bool FreePorts(int* a, int* b) {
  util::UniqueFd fds[2];
  int* out[2] = {a, b};
  for (int i = 0; i < 2; ++i) {
    fds[i].Reset(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof addr;
    if (!fds[i].valid() || ::bind(fds[i].get(), reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
        ::getsockname(fds[i].get(), reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
      return false;
    }
    *out[i] = ntohs(addr.sin_port);
  }
  return true;
}

class ServiceProcess {
 public:
  ServiceProcess(std::string binary, std::vector<std::string> args)
      : binary_(std::move(binary)), args_(std::move(args)) {}
  ~ServiceProcess() { Stop(SIGKILL); }

  /// Starts the process on free ports and waits until its gRPC health check says SERVING.
  /// False when it exits first or is not serving within `timeout`. A start that loses its
  /// ports to another process in the meantime is retried on new ones.
  bool Start(std::chrono::seconds timeout = std::chrono::seconds(60)) {
    for (int attempt = 0; attempt < 3; ++attempt) {
      log_ = "/tmp/ilot_itest_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++) +
             ".log";
      if (!FreePorts(&port_, &metrics_port_)) return false;
      if (!Spawn()) return false;
      if (WaitServing(timeout)) return true;
      if (!proc_.reaped() || log().find("cannot listen on") == std::string::npos) break;
    }
    Stop(SIGKILL);
    return false;
  }

  /// Stops the process (SIGTERM) and starts it again on the same ports, so that its clients
  /// reconnect to the address they have; waits until it is SERVING as Start does.
  bool Restart(std::chrono::seconds timeout = std::chrono::seconds(60)) {
    Stop(SIGTERM);
    if (!Spawn()) return false;
    if (WaitServing(timeout)) return true;
    Stop(SIGKILL);
    return false;
  }

  /// Sends `sig` and waits; returns the wait status (or -1 when not running).
  int Stop(int sig = SIGTERM) {
    if (proc_.reaped()) return -1;
    proc_.Kill(sig);
    return proc_.Wait().raw;
  }

  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  int metrics_port() const { return metrics_port_; }
  std::string log() const {
    std::ifstream in(log_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  // Spawns the binary on port_ / metrics_port_, its stderr into log_ (a restart replaces it).
  bool Spawn() {
    std::vector<std::string> argv = {binary_, "--listen", address(), "--metrics-listen",
                                     "127.0.0.1:" + std::to_string(metrics_port_)};
    argv.insert(argv.end(), args_.begin(), args_.end());
    insecure_ = std::find(args_.begin(), args_.end(), "--insecure") != args_.end();
    if (!insecure_) argv.insert(argv.end(), {"--tls-dir", TlsDir()});
    util::SpawnOptions o;
    o.err = util::Stream::kFile;
    o.err_path = log_;
    auto proc = util::Subprocess::Spawn(argv, o);
    if (!proc.ok()) {
      std::fprintf(stderr, "ServiceProcess: %s\n", std::string(proc.status().message()).c_str());
      return false;
    }
    proc_ = std::move(*proc);
    return true;
  }

  // Waits until the port accepts connections, then asks grpc.health.v1 Check until SERVING;
  // false when the process ends or time runs out.
  bool WaitServing(std::chrono::seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (!Listening()) {
      if (proc_.TryWait() || std::chrono::steady_clock::now() >= end) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    auto health = ::grpc::health::v1::Health::NewStub(
        rpc::MakeChannel(address(), *Credentials("ops", insecure_)));
    while (std::chrono::steady_clock::now() < end) {
      if (proc_.TryWait()) return false;
      grpc::ClientContext ctx;
      ctx.set_wait_for_ready(true);
      rpc::SetDeadline(ctx, std::chrono::seconds(2));
      ::grpc::health::v1::HealthCheckResponse resp;
      if (health->Check(&ctx, {}, &resp).ok() &&
          resp.status() == ::grpc::health::v1::HealthCheckResponse::SERVING) {
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  // True when a TCP connection to the gRPC port succeeds.
  bool Listening() const {
    util::UniqueFd fd(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port_));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return fd.valid() && ::connect(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }

  std::string binary_;
  std::vector<std::string> args_;
  std::string log_;
  util::Subprocess proc_;
  int port_ = 0, metrics_port_ = 0;
  bool insecure_ = false;
  static inline int counter_ = 0;
};

/// GET `path` from 127.0.0.1:port over HTTP/1.0 (the Prometheus /metrics); "" on failure.
inline std::string HttpGet(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return "";
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
  if (::write(fd, req.data(), req.size()) < 0) {
    ::close(fd);
    return "";
  }
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return out;
}

}  // namespace ilot::testing
