// One way to open every client channel: address, the process's credentials (security.h: mutual
// TLS or loopback plaintext, bearer token), message-size limits, keepalive; and deadlines.
//   auto channel = ilot::rpc::MakeChannel("127.0.0.1:50051", *credentials);
//   grpc::ClientContext ctx; ilot::rpc::SetDeadline(ctx, std::chrono::seconds(5));
#pragma once
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/rpc/security.h"
#include "ilot/util/cli.h"

namespace ilot::rpc {

inline std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address,
                                                  const Credentials& credentials) {
  return credentials.Channel(address);
}

inline void SetDeadline(grpc::ClientContext& ctx, std::chrono::milliseconds timeout) {
  ctx.set_deadline(std::chrono::system_clock::now() + timeout);
}

/// A channel for a command-line client: credentials from its flags (Security::FromArgs, with
/// `--identity NAME` choosing the --tls-dir files, default `default_identity`).
absl::StatusOr<std::shared_ptr<grpc::Channel>> ChannelFromArgs(const cli::Args& args,
                                                               const std::string& address,
                                                               const std::string& default_identity);

/// grpc::Status -> absl::Status (codes map one to one).
absl::Status ToAbsl(const grpc::Status& s);
/// absl::Status -> grpc::Status.
grpc::Status ToGrpc(const absl::Status& s);

}  // namespace ilot::rpc
