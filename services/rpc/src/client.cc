#include "ilot/rpc/client.h"

namespace ilot::rpc {

absl::StatusOr<std::shared_ptr<grpc::Channel>> ChannelFromArgs(
    const cli::Args& args, const std::string& address, const std::string& default_identity) {
  auto security = Security::FromArgs(args, cli::FlagOr(args, "--identity", default_identity));
  if (!security.ok()) return security.status();
  auto creds = Credentials::Load(*security);
  if (!creds.ok()) return creds.status();
  return (*creds)->Channel(address);
}

absl::Status ToAbsl(const grpc::Status& s) {
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

grpc::Status ToGrpc(const absl::Status& s) {
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

}  // namespace ilot::rpc
