// Test helper: runs an ilot service binary as a real process on loopback and stops it. Start()
// picks two free loopback ports (bind to port 0), passes them as --listen / --metrics-listen and
// waits until the service answers grpc.health.v1 Check with SERVING.
//   ServiceProcess svc("build/bin/lut-job", {"--cache", dir});
//   ASSERT_TRUE(svc.Start()); auto ch = ilot::testing::Channel(svc.address());   // as ops
// Every service runs with mutual TLS from the test run's development certificates (CTest
// fixture `dev_certs`: scripts/dev_certs.sh into <build>/test-certs) unless its arguments say
// --insecure; Channel() connects as a given identity ("ops", "planning", "mes", ...).
// CellProcesses starts the whole cell (or the part of it a test does not stand in for).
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
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/rpc/client.h"
#include "ilot/util/subprocess.h"

namespace ilot::testing {

#ifndef ILOT_TEST_TLS_DIR
#define ILOT_TEST_TLS_DIR ""
#endif
#ifndef ILOT_BIN_DIR
#define ILOT_BIN_DIR ""
#endif

/// The development CA and certificates (the test run's; a program outside the tests, such as
/// `ilot-bench load`, sets its own here before starting anything).
inline std::string& TlsDirSetting() {
  static std::string dir = ILOT_TEST_TLS_DIR;
  return dir;
}
inline std::string TlsDir() { return TlsDirSetting(); }
/// Where the service binaries are (the build's bin/; settable as TlsDirSetting()).
inline std::string& BinDirSetting() {
  static std::string dir = ILOT_BIN_DIR;
  return dir;
}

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

/// scenarios/scara-table.yaml with the robot path made absolute (the text is written elsewhere),
/// a leg-height LiDAR along the aisle added (people are tracked, moving obstacles are not taken
/// for people as with the camera alone) and `people_yaml` (a whole `people:` section) instead of
/// its own people. Empty when the file cannot be read (the services then refuse it).
inline std::string ScaraTableWithLidar(const std::string& people_yaml) {
  std::ifstream in("scenarios/scara-table.yaml");
  std::stringstream buf;
  buf << in.rdbuf();
  std::string s = buf.str();
  if (s.empty()) return s;
  const std::string robot = "../robots/";
  s.replace(s.find(robot), robot.size(), std::filesystem::absolute("robots").string() + "/");
  const std::string safety = s.substr(s.find("\nsafety:") + 1);
  s = s.substr(0, s.find("people:"));
  s += "  - {name: lidar, type: lidar, xy: [-0.45, 0.75], height: 0.20, yaw_deg: 0,\n"
       "     angle_min_deg: -90, angle_max_deg: 90, increment_deg: 0.5, max_range_m: 6,\n"
       "     rate_hz: 15, noise_m: 0.01}\n";
  return s + safety + people_yaml;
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
  /// The running process's pid, -1 once it has ended.
  pid_t pid() const { return proc_.pid(); }
  /// False once the process has ended (it is reaped then).
  bool running() { return !proc_.reaped() && !proc_.TryWait(); }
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

/// The cell's services as processes on loopback with mutual TLS (TlsDir()), started in
/// dependency order and wired to each other: ilot-sim -> perception --sim -> cspace --perception
/// -> planning --cspace; safety-monitor follows perception, cspace and planning and commands the
/// simulator; mission drives planning, the controller and cspace and follows the monitor. Each
/// piece can be left out (a test standing in for it); a peer that is not started is not named
/// on the command line unless an address is given for it (mission then uses the port table).
///   testing::CellConfig c;  c.scenario = s;  c.lut = l;  c.planning_robot = r;  c.db = d;
///   testing::CellProcesses cell(c);
///   ASSERT_TRUE(cell.Start()) << cell.Logs();
///   cell.mission->Stop(SIGKILL); ASSERT_TRUE(cell.mission->Restart());   // same ports
struct CellConfig {
  std::string scenario;        ///< every service's --scenario
  std::string lut;             ///< cspace --lut
  std::string planning_robot;  ///< planning / safety-monitor / mission --robot
  std::string grid;            ///< perception / safety-monitor --grid ("": the scenario's)
  std::string db;              ///< mission --db
  bool sim = true, perception = true, cspace = true, planning = true, safety_monitor = true,
       mission = true;
  /// Addresses for pieces not started (a test's stand-in), when the test has them already.
  std::string safety_address;
  /// Extra arguments per service (after the wiring).
  std::vector<std::string> sim_args, perception_args, cspace_args, planning_args, monitor_args,
      mission_args;
};

class CellProcesses {
 public:
  explicit CellProcesses(CellConfig config) : c_(std::move(config)) {}

  /// StartServices() and StartMission().
  bool Start() { return StartServices() && StartMission(); }

  /// Starts every configured service but the mission service, each once SERVING.
  bool StartServices() {
    if (c_.sim) {
      std::vector<std::string> a = {"--scenario", c_.scenario};
      // Without a safety monitor nobody supervises the simulator.
      if (!c_.safety_monitor) a.insert(a.end(), {"--supervisor-deadline-ms", "0"});
      if (!Launch(sim, "ilot-sim", a, c_.sim_args)) return false;
    }
    if (c_.perception) {
      std::vector<std::string> a = {"--scenario", c_.scenario};
      if (!c_.grid.empty()) a.insert(a.end(), {"--grid", c_.grid});
      if (sim) a.insert(a.end(), {"--sim", sim->address()});
      if (!Launch(perception, "perception", a, c_.perception_args)) return false;
    }
    if (c_.cspace) {
      std::vector<std::string> a = {"--lut", c_.lut};
      if (perception) {
        a.insert(a.end(), {"--scenario", c_.scenario, "--perception", perception->address()});
      }
      if (!Launch(cspace, "cspace", a, c_.cspace_args)) return false;
    }
    if (c_.planning) {
      std::vector<std::string> a = {"--robot", c_.planning_robot};
      if (cspace) a.insert(a.end(), {"--cspace", cspace->address()});
      if (!Launch(planning, "planning", a, c_.planning_args)) return false;
    }
    if (c_.safety_monitor) {
      std::vector<std::string> a = {"--scenario", c_.scenario, "--robot", c_.planning_robot};
      if (!c_.grid.empty()) a.insert(a.end(), {"--grid", c_.grid});
      for (const auto& [flag, p] : {std::pair{"--perception", perception.get()},
                                    {"--cspace", cspace.get()},
                                    {"--planning", planning.get()},
                                    {"--controller", sim.get()}}) {
        if (p != nullptr) a.insert(a.end(), {flag, p->address()});
      }
      if (!Launch(monitor, "safety-monitor", a, c_.monitor_args)) return false;
    }
    return true;
  }

  /// Starts the mission service on the others (`safety_address`: a stand-in monitor's, which
  /// replaces the config's).
  bool StartMission(const std::string& safety_address = "") {
    if (!c_.mission) return true;
    if (!safety_address.empty()) c_.safety_address = safety_address;
    std::vector<std::string> a = {"--scenario", c_.scenario, "--db", c_.db};
    if (!c_.planning_robot.empty()) a.insert(a.end(), {"--robot", c_.planning_robot});
    if (monitor) {
      a.insert(a.end(), {"--safety", monitor->address()});
    } else if (!c_.safety_address.empty()) {
      a.insert(a.end(), {"--safety", c_.safety_address});
    }
    for (const auto& [flag, p] : {std::pair{"--planning", planning.get()},
                                  {"--controller", sim.get()},
                                  {"--cspace", cspace.get()},
                                  {"--perception", perception.get()}}) {
      if (p != nullptr) a.insert(a.end(), {flag, p->address()});
    }
    return Launch(mission, "mission", a, c_.mission_args);
  }

  /// Every started service's log, each under its name.
  std::string Logs() const {
    std::string out;
    for (const auto& [name, p] : All()) out += name + ":\n" + p->log() + "\n";
    return out;
  }
  /// The started services by name ("ilot-sim", "perception", ..., "mission").
  std::vector<std::pair<std::string, ServiceProcess*>> All() const {
    std::vector<std::pair<std::string, ServiceProcess*>> out;
    for (const auto& [name, p] : {std::pair{"ilot-sim", sim.get()},
                                  {"perception", perception.get()},
                                  {"cspace", cspace.get()},
                                  {"planning", planning.get()},
                                  {"safety-monitor", monitor.get()},
                                  {"mission", mission.get()}}) {
      if (p != nullptr) out.emplace_back(name, p);
    }
    return out;
  }
  const CellConfig& config() const { return c_; }

  std::unique_ptr<ServiceProcess> sim, perception, cspace, planning, monitor, mission;

 private:
  static bool Launch(std::unique_ptr<ServiceProcess>& p, const std::string& binary,
                     std::vector<std::string> args, const std::vector<std::string>& extra) {
    args.insert(args.end(), extra.begin(), extra.end());
    p = std::make_unique<ServiceProcess>(BinDirSetting() + "/" + binary, std::move(args));
    return p->Start();
  }
  CellConfig c_;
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
