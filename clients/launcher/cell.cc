#include "cell.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <fstream>
#include <sstream>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/clock.h"

namespace ilot::launcher {
namespace {

constexpr int64_t kMs = 1000000;

int FreePort() {
  util::UniqueFd fd(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  if (fd.valid() && ::bind(fd.get(), reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
      ::getsockname(fd.get(), reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    return ntohs(a.sin_port);
  }
  return 0;
}

}  // namespace

std::string Tail(const std::string& path, std::size_t bytes) {
  std::ifstream in(path);
  if (!in) return "";
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  return s.size() > bytes ? s.substr(s.size() - bytes) : s;
}

Cell::Cell(std::string bin_dir, std::string run_dir, std::string certs_dir, bool free_ports,
           std::function<void(const std::string&)> log)
    : bin_(std::move(bin_dir)),
      run_(std::move(run_dir)),
      certs_(std::move(certs_dir)),
      free_ports_(free_ports),
      log_(std::move(log)) {}

Cell::~Cell() { Stop(); }

absl::Status Cell::LoadCredentials() {
  rpc::Security s;
  s.ca_path = certs_ + "/ca.pem";
  s.cert_path = certs_ + "/ops.pem";
  s.key_path = certs_ + "/ops.key";
  auto c = rpc::Credentials::Load(s);
  if (!c.ok()) return c.status();
  ops_ = *std::move(c);
  return absl::OkStatus();
}

std::shared_ptr<grpc::Channel> Cell::Channel(const std::string& address) const {
  return rpc::MakeChannel(address, *ops_);
}

absl::Status Cell::Spawn(Process& p) {
  util::SpawnOptions o;
  o.out = util::Stream::kFile;
  o.out_path = run_ + "/" + p.name + ".log";
  o.err = util::Stream::kFile;
  // Each start gets its own stderr file, so a crash's log survives the restart.
  p.err_path = run_ + "/" + p.name + (p.restarts ? "." + std::to_string(p.restarts) : "") + ".err";
  o.err_path = p.err_path;
  auto proc = util::Subprocess::Spawn(p.argv, o);
  if (!proc.ok()) return proc.status();
  p.proc = *std::move(proc);
  return absl::OkStatus();
}

bool Cell::WaitServing(Process& p, int timeout_s) {
  auto health = grpc::health::v1::Health::NewStub(Channel(p.address()));
  const util::Clock& clock = util::RealClock::Instance();
  const int64_t end = clock.MonotonicNs() + int64_t{timeout_s} * 1000 * kMs;
  while (clock.MonotonicNs() < end && !stopping_) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::milliseconds(500));
    grpc::health::v1::HealthCheckResponse resp;
    if (health->Check(&ctx, {}, &resp).ok() &&
        resp.status() == grpc::health::v1::HealthCheckResponse::SERVING) {
      return true;
    }
    if (p.proc.TryWait()) return false;
    clock.SleepFor(100 * kMs, {});
  }
  return false;
}

absl::StatusOr<std::string> Cell::Reserve(const std::string& name) {
  for (const auto& r : reserved_) {
    if (r->name == name) return r->address();
  }
  auto p = std::make_unique<Process>();
  p->name = name;
  const auto entry = rpc::ports::Find(name);
  if (free_ports_ || !entry) {
    p->port = FreePort();
    p->metrics = FreePort();
  } else {
    p->port = entry->grpc;
    p->metrics = entry->metrics;
  }
  if (p->port == 0 || p->metrics == 0) return absl::UnavailableError("no free loopback port");
  reserved_.push_back(std::move(p));
  return reserved_.back()->address();
}

absl::StatusOr<const Process*> Cell::Start(const std::string& name, const std::string& binary,
                                           std::vector<std::string> args) {
  if (auto r = Reserve(name); !r.ok()) return r.status();
  auto it = std::find_if(reserved_.begin(), reserved_.end(),
                         [&](const auto& r) { return r->name == name; });
  std::unique_ptr<Process> p = std::move(*it);
  reserved_.erase(it);
  p->argv = {bin_ + "/" + binary};
  p->argv.insert(p->argv.end(), args.begin(), args.end());
  for (const std::string& a :
       {std::string("--listen"), p->address(), std::string("--metrics-listen"),
        "127.0.0.1:" + std::to_string(p->metrics), std::string("--tls-dir"), certs_}) {
    p->argv.push_back(a);
  }
  if (auto st = Spawn(*p); !st.ok()) return st;
  if (!WaitServing(*p, 90)) {
    const std::string err = Tail(p->err_path);
    p->proc.Kill(SIGKILL);
    p->proc.Wait();
    return absl::UnavailableError(name + " did not become SERVING on " + p->address() + " (" +
                                  p->err_path + "):\n" + err);
  }
  std::lock_guard<std::mutex> lock(mu_);
  procs_.push_back(std::move(p));
  return procs_.back().get();
}

void Cell::Supervise() {
  supervisor_ = std::jthread([this](std::stop_token stop) {
    const util::Clock& clock = util::RealClock::Instance();
    while (!stop.stop_requested() && !stopping_) {
      std::vector<Process*> ended;
      {
        std::lock_guard<std::mutex> lock(mu_);
        for (auto& p : procs_) {
          if (p->restarts <= kMaxRestarts && p->proc.TryWait()) ended.push_back(p.get());
        }
      }
      if (!ended.empty()) {
        // A Ctrl-C from the terminal reaches the children too: give the launcher's own handler
        // the time to say so before calling it a crash.
        clock.SleepFor(500 * kMs, stop);
        if (stopping_ || stop.stop_requested()) return;
      }
      for (Process* p : ended) {
        const std::string how = p->proc.status().ToString();
        if (p->restarts == kMaxRestarts) {
          log_(p->name + " ended (" + how + "): restarted " + std::to_string(kMaxRestarts) +
               " times already, left down; stderr: " + p->err_path);
          ++p->restarts;
          continue;
        }
        ++p->restarts;
        const std::string old_err = p->err_path;
        const absl::Status st = Spawn(*p);
        log_(p->name + " ended (" + how + ", stderr " + old_err + "): restart " +
             std::to_string(p->restarts) +
             (st.ok() ? "" : " failed: " + std::string(st.message())));
        std::lock_guard<std::mutex> lock(mu_);
        restart_log_.push_back(p->name + " (" + how + ")");
      }
      clock.SleepFor(200 * kMs, stop);
    }
  });
}

void Cell::Stop() {
  stopping_ = true;
  if (supervisor_.joinable()) {
    supervisor_.request_stop();
    supervisor_.join();
  }
  std::lock_guard<std::mutex> lock(mu_);
  const util::Clock& clock = util::RealClock::Instance();
  for (auto it = procs_.rbegin(); it != procs_.rend(); ++it) {
    Process& p = **it;
    if (p.proc.reaped()) continue;
    p.proc.Kill(SIGTERM);
    const int64_t end = clock.MonotonicNs() + 5000 * kMs;
    while (!p.proc.TryWait() && clock.MonotonicNs() < end) clock.SleepFor(20 * kMs, {});
    if (!p.proc.reaped()) {
      log_(p.name + " did not end within 5 s of SIGTERM: SIGKILL");
      p.proc.Kill(SIGKILL);
      p.proc.Wait();
    }
  }
  procs_.clear();
}

bool Cell::Signal(const std::string& name, int sig) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& p : procs_) {
    if (p->name == name && !p->proc.reaped()) return p->proc.Kill(sig);
  }
  return false;
}

std::vector<std::string> Cell::RestartLog() const {
  std::lock_guard<std::mutex> lock(mu_);
  return restart_log_;
}

}  // namespace ilot::launcher
