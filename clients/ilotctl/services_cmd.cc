// ilotctl services --server ADDR|NAME: lists a server's gRPC services (server reflection) and
// its health status, as JSON. NAME is a service of the port table (ilot/rpc/ports.h).
#include <cstdio>

#include "grpc/health/v1/health.grpc.pb.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/cli.h"

namespace ilot {
namespace {

int RunServices(const cli::Args& args) {
  const auto flag = cli::Flag(args, "--server");
  if (!flag) {
    std::fprintf(stderr, "usage: ilotctl services --server ADDR|NAME\n  NAME:");
    for (const auto& p : rpc::ports::kAll) {
      std::fprintf(stderr, " %.*s (%s)", static_cast<int>(p.name.size()), p.name.data(),
                   p.listen().c_str());
    }
    std::fprintf(stderr, "\n");
    return 2;
  }
  const auto server = std::optional<std::string>(rpc::ports::ResolveAddress(*flag));
  auto made = rpc::ChannelFromArgs(args, *server, "ops");
  if (!made.ok()) {
    std::fprintf(stderr, "ilotctl services: %s\n", std::string(made.status().message()).c_str());
    return 2;
  }
  auto channel = *std::move(made);
  grpc::ClientContext hctx;
  rpc::SetDeadline(hctx, std::chrono::seconds(5));
  ::grpc::health::v1::HealthCheckResponse health;
  const auto hs = ::grpc::health::v1::Health::NewStub(channel)->Check(&hctx, {}, &health);
  if (!hs.ok()) {
    std::fprintf(stderr, "ilotctl services: %s: %s\n", server->c_str(), hs.error_message().c_str());
    return 1;
  }
  grpc::ClientContext rctx;
  rpc::SetDeadline(rctx, std::chrono::seconds(5));
  auto stream =
      ::grpc::reflection::v1alpha::ServerReflection::NewStub(channel)->ServerReflectionInfo(&rctx);
  ::grpc::reflection::v1alpha::ServerReflectionRequest req;
  req.set_list_services("*");
  stream->Write(req);
  stream->WritesDone();
  ::grpc::reflection::v1alpha::ServerReflectionResponse resp;
  std::string names;
  while (stream->Read(&resp)) {
    for (const auto& s : resp.list_services_response().service()) {
      names += (names.empty() ? "\"" : ",\"") + s.name() + "\"";
    }
  }
  const auto rs = stream->Finish();
  if (!rs.ok()) {
    std::fprintf(stderr, "ilotctl services: reflection: %s\n", rs.error_message().c_str());
    return 1;
  }
  std::printf("{\"server\":\"%s\",\"health\":\"%s\",\"services\":[%s]}\n", server->c_str(),
              ::grpc::health::v1::HealthCheckResponse::ServingStatus_Name(health.status()).c_str(),
              names.c_str());
  return 0;
}

const cli::Registrar kReg{"services", "list a server's gRPC services and health", &RunServices};

}  // namespace
}  // namespace ilot
