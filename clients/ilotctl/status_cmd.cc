// ilotctl status [--services NAME,...] [--addr NAME=ADDR,...] [--timeout-ms N] [--json]: one
// grpc.health.v1 Check of every service of the port table (ilot/rpc/ports.h), in parallel, as one
// table (service, address, status, round trip). --services checks only those; --addr moves a
// service off its default address (a cell on other ports). Exit code 0 when every service checked
// is SERVING, 1 otherwise, 2 for a bad command line.
#include <chrono>
#include <cstdio>
#include <map>
#include <thread>

#include "absl/strings/str_split.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/cli.h"
#include "ilot/util/clock.h"

namespace ilot {
namespace {

struct Row {
  std::string name, address, status, error;
  double rtt_ms = 0;
  bool serving = false;
};

Row MakeRow(const std::string& name, const std::string& address) {
  Row r;
  r.name = name;
  r.address = address;
  return r;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

int RunStatus(const cli::Args& args) {
  constexpr char kUsage[] =
      "usage: ilotctl status [--services NAME,...] [--addr NAME=ADDR,...] [--timeout-ms N] "
      "[--json] [--identity NAME] [TLS flags]";
  if (cli::HasFlag(args, "--help")) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  const absl::StatusOr<int> timeout_ms = cli::FlagInt(args, "--timeout-ms", 2000, 1, 600000);
  if (!timeout_ms.ok()) return cli::UsageError("ilotctl status", timeout_ms.status());
  std::map<std::string, std::string> address;
  for (const auto& p : rpc::ports::kAll) address[std::string(p.name)] = p.listen();
  if (const auto a = cli::Flag(args, "--addr")) {
    for (const std::string& item :
         std::vector<std::string>(absl::StrSplit(*a, ',', absl::SkipEmpty()))) {
      const std::vector<std::string> kv = absl::StrSplit(item, absl::MaxSplits('=', 1));
      if (kv.size() != 2 || kv[1].empty() || !address.contains(kv[0])) {
        return cli::UsageError("ilotctl status",
                               absl::InvalidArgumentError("--addr '" + item +
                                                          "': expected NAME=ADDR with NAME a "
                                                          "service of the port table"));
      }
      address[kv[0]] = kv[1];
    }
  }
  std::vector<Row> rows;
  if (const auto s = cli::Flag(args, "--services")) {
    for (const std::string& name :
         std::vector<std::string>(absl::StrSplit(*s, ',', absl::SkipEmpty()))) {
      if (!address.contains(name)) {
        return cli::UsageError("ilotctl status", absl::InvalidArgumentError(
                                                     "--services: unknown service '" + name + "'"));
      }
      rows.push_back(MakeRow(name, address[name]));
    }
    if (rows.empty()) {
      return cli::UsageError("ilotctl status", absl::InvalidArgumentError("--services: empty"));
    }
  } else {
    for (const auto& p : rpc::ports::kAll) {
      rows.push_back(MakeRow(std::string(p.name), address[std::string(p.name)]));
    }
  }
  // Channels first (a bad TLS flag is a usage error), then every check at once.
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  for (const Row& r : rows) {
    auto made = rpc::ChannelFromArgs(args, r.address, "ops");
    if (!made.ok()) return cli::UsageError("ilotctl status", made.status());
    channels.push_back(*std::move(made));
  }
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    threads.emplace_back([&, i] {
      Row& r = rows[i];
      grpc::ClientContext ctx;
      rpc::SetDeadline(ctx, std::chrono::milliseconds(*timeout_ms));
      ::grpc::health::v1::HealthCheckResponse resp;
      const util::Clock& clock = util::RealClock::Instance();
      const int64_t t0 = clock.MonotonicNs();
      const grpc::Status st =
          ::grpc::health::v1::Health::NewStub(channels[i])->Check(&ctx, {}, &resp);
      r.rtt_ms = clock.MsSince(t0);
      if (!st.ok()) {
        r.status = "UNREACHABLE";
        r.error = st.error_message();
        return;
      }
      r.status = ::grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status());
      r.serving = resp.status() == ::grpc::health::v1::HealthCheckResponse::SERVING;
    });
  }
  for (std::thread& t : threads) t.join();
  bool all = true;
  for (const Row& r : rows) all = all && r.serving;
  if (cli::HasFlag(args, "--json")) {
    std::string out = "{\"all_serving\":" + std::string(all ? "true" : "false") + ",\"services\":[";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      char rtt[32];
      std::snprintf(rtt, sizeof rtt, "%.2f", r.rtt_ms);
      out += (i ? "," : "") + std::string("{\"name\":") + JsonString(r.name) +
             ",\"address\":" + JsonString(r.address) + ",\"status\":" + JsonString(r.status) +
             ",\"serving\":" + (r.serving ? "true" : "false") + ",\"rtt_ms\":" + rtt +
             ",\"error\":" + JsonString(r.error) + "}";
    }
    std::printf("%s]}\n", out.c_str());
  } else {
    std::printf("%-16s %-22s %-12s %8s  %s\n", "SERVICE", "ADDRESS", "STATUS", "RTT_MS", "ERROR");
    for (const Row& r : rows) {
      std::printf("%-16s %-22s %-12s %8.1f  %s\n", r.name.c_str(), r.address.c_str(),
                  r.status.c_str(), r.rtt_ms, r.error.c_str());
    }
  }
  return all ? 0 : 1;
}

const cli::Registrar kReg{"status", "gRPC health of every service of the port table, one table",
                          &RunStatus};

}  // namespace
}  // namespace ilot
