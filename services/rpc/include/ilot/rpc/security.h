// Transport security and caller identity for every ilot gRPC server and client channel.
//
// Mutual TLS is the default: a server presents its certificate and verifies client certificates
// against the CA; a client verifies the server and presents its own. A caller's role comes from
// the URI SAN `urn:ilot:role:<role>` of its certificate, or from a bearer token
// (`authorization: Bearer <token>`) found in the server's token file (SHA-256 of each token,
// compared in constant time). Each RPC names the roles allowed to call it in its proto
// (`option (ilot.v1.allow) = ...`, proto/ilot/v1/auth.proto); a method without the option is
// closed, health checking is open to all. `--insecure` is plaintext on loopback only (gRPC local
// credentials refuse any other peer), for development; identities then come from tokens only.
//
//   auto security = rpc::Security::FromArgs(args, "planning");      // --tls-dir, --insecure, ...
//   auto creds = rpc::Credentials::Load(*security);                 // reads and checks the files
//   auto channel = creds->Channel("127.0.0.1:50062");               // a client channel
//   auto role = rpc::CallerRole(*server_context);                   // inside a handler
#pragma once
#include <grpcpp/grpcpp.h>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "ilot/util/cli.h"
#include "ilot/v1/auth.pb.h"

namespace ilot::rpc {

/// Where a process's credentials are (paths only; Credentials::Load reads them).
struct Security {
  bool insecure = false;    ///< plaintext on loopback (development)
  std::string ca_path;      ///< PEM CA that signs every peer's certificate
  std::string cert_path;    ///< PEM certificate (chain) of this process
  std::string key_path;     ///< PEM private key of this process
  std::string tokens_path;  ///< server: accepted bearer tokens (optional)
  std::string token_path;   ///< client: file holding the bearer token to send (optional)

  /// Reads --insecure, --tls-dir DIR (DIR/ca.pem, DIR/<identity>.pem, DIR/<identity>.key;
  /// the environment's ILOT_TLS_DIR when the flag is absent), --tls-ca, --tls-cert, --tls-key
  /// (override the directory's files), --tokens FILE and --token-file FILE.
  /// InvalidArgument when neither TLS files nor --insecure are given, or both.
  static absl::StatusOr<Security> FromArgs(const cli::Args& args, const std::string& identity);
  /// The flags FromArgs reads, for usage texts.
  static const char* Usage();
};

/// A caller as the server authenticated it.
struct Caller {
  v1::Role role = v1::ROLE_UNSPECIFIED;
  std::string name;  ///< certificate common name or token name
};

/// Bearer tokens a server accepts: lines `<role> <name> sha256:<64 hex digits>` ('#' comments).
class TokenStore {
 public:
  static absl::StatusOr<TokenStore> Load(const std::string& path);
  static absl::StatusOr<TokenStore> Parse(const std::string& text, const std::string& origin);
  /// The token's caller, comparing its SHA-256 against every entry in constant time.
  [[nodiscard]] std::optional<Caller> Find(absl::string_view token) const;
  [[nodiscard]] std::size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    Caller caller;
    std::array<unsigned char, 32> sha256;
  };
  std::vector<Entry> entries_;
};

/// "ops" for ROLE_OPS; nullopt for an unknown name.
std::optional<v1::Role> RoleFromName(absl::string_view name);
std::string RoleName(v1::Role role);

/// Roles allowed to call `method` ("/ilot.v1.Service/Method"), from the proto option; nullopt
/// for a method the linked protos do not declare.
std::optional<std::vector<v1::Role>> AllowedRoles(absl::string_view method);
/// True for methods open to every caller (gRPC health checking).
bool IsOpenMethod(absl::string_view method);
/// `method` if the linked protos declare it (or it is health or reflection), else "unknown":
/// a bounded metric label whatever clients send.
std::string MethodLabel(absl::string_view method);

/// True for an address on the loopback interface ("127.x.x.x:port", "localhost:port",
/// "[::1]:port").
bool IsLoopbackAddress(absl::string_view address);

/// The caller's role set by the server's authentication (ROLE_UNSPECIFIED for open methods).
v1::Role CallerRole(const grpc::ServerContext& ctx);
/// The caller's name, "" when unauthenticated.
std::string CallerName(const grpc::ServerContext& ctx);

/// Loaded credentials of one process: builds server credentials and client channels.
class Credentials {
 public:
  /// Reads every file named by `security`; InvalidArgument naming the file when one is missing,
  /// unreadable or not PEM.
  static absl::StatusOr<std::shared_ptr<const Credentials>> Load(const Security& security);

  [[nodiscard]] bool insecure() const { return insecure_; }
  /// Server credentials for `service` with the authentication and access check installed;
  /// `decisions` (optional) is called once per decision with (method label, result).
  [[nodiscard]] std::shared_ptr<grpc::ServerCredentials> ServerCredentials(
      std::function<void(const std::string& method, const char* result)> decisions) const;
  /// A client channel to `address` with this process's identity, keepalive and message limits.
  [[nodiscard]] std::shared_ptr<grpc::Channel> Channel(const std::string& address,
                                                       int max_receive_message_bytes = 64
                                                                                       << 20) const;

 private:
  bool insecure_ = false;
  std::string ca_pem_, cert_pem_, key_pem_, token_;
  std::shared_ptr<const TokenStore> tokens_;
};

}  // namespace ilot::rpc
