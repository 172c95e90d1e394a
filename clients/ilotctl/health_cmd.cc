// ilotctl health --server ADDR|NAME [--service NAME] [--timeout-ms N]: one grpc.health.v1 Check,
// for container health checks and Kubernetes exec probes (a kubelet `grpc:` probe speaks
// plaintext only, and ilot's servers speak mutual TLS). Prints the status; exit code 0 when
// SERVING, 1 when not serving or unreachable, 2 for a bad command line. --service asks about one
// service by its full name (e.g. ilot.v1.PlanningService); default: the server as a whole.
#include <cstdio>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/cli.h"

namespace ilot {
namespace {

int RunHealth(const cli::Args& args) {
  const auto flag = cli::Flag(args, "--server");
  if (!flag) {
    std::fprintf(stderr,
                 "usage: ilotctl health --server ADDR|NAME [--service NAME] [--timeout-ms N] "
                 "[--identity NAME] [%s]\n",
                 rpc::Security::Usage());
    return 2;
  }
  const absl::StatusOr<int> timeout_ms = cli::FlagInt(args, "--timeout-ms", 3000, 1, 600000);
  if (!timeout_ms.ok()) return cli::UsageError("ilotctl health", timeout_ms.status());
  const std::string server = rpc::ports::ResolveAddress(*flag);
  auto made = rpc::ChannelFromArgs(args, server, "ops");
  if (!made.ok()) return cli::UsageError("ilotctl health", made.status());
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::milliseconds(*timeout_ms));
  ::grpc::health::v1::HealthCheckRequest req;
  req.set_service(cli::FlagOr(args, "--service", ""));
  ::grpc::health::v1::HealthCheckResponse resp;
  const grpc::Status st = ::grpc::health::v1::Health::NewStub(*made)->Check(&ctx, req, &resp);
  if (!st.ok()) {
    std::printf("%s: UNREACHABLE (gRPC code %d: %s)\n", server.c_str(),
                static_cast<int>(st.error_code()), st.error_message().c_str());
    return 1;
  }
  const std::string status =
      ::grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status());
  std::printf("%s: %s\n", server.c_str(), status.c_str());
  return resp.status() == ::grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 1;
}

const cli::Registrar kReg{"health", "one gRPC health check: exit 0 when SERVING", &RunHealth};

}  // namespace
}  // namespace ilot
