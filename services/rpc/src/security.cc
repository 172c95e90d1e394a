#include "ilot/rpc/security.h"

#include <google/protobuf/descriptor.h>
#include <grpcpp/security/auth_metadata_processor.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/support/client_interceptor.h>
#include <openssl/crypto.h>
#include <openssl/sha.h>
#include <sys/stat.h>

#include <array>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace ilot::rpc {
namespace {

constexpr absl::string_view kRoleSanPrefix = "urn:ilot:role:";
constexpr const char* kRoleProperty = "ilot_role";
constexpr const char* kNameProperty = "ilot_caller";
constexpr std::array<absl::string_view, 2> kOpenMethods = {"/grpc.health.v1.Health/Check",
                                                           "/grpc.health.v1.Health/Watch"};
constexpr absl::string_view kReflectionMethod =
    "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo";

absl::StatusOr<std::string> ReadFile(const std::string& path, const char* what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return absl::InvalidArgumentError(absl::StrCat(what, " ", path, ": no such file"));
  }
  if (!S_ISREG(st.st_mode)) {
    return absl::InvalidArgumentError(absl::StrCat(what, " ", path, ": not a regular file"));
  }
  if (st.st_size > (1 << 20)) {
    return absl::InvalidArgumentError(absl::StrCat(what, " ", path, ": larger than 1 MiB"));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::InvalidArgumentError(absl::StrCat(what, " ", path, ": cannot read"));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

absl::StatusOr<std::string> ReadPem(const std::string& path, const char* what,
                                    absl::string_view marker) {
  auto text = ReadFile(path, what);
  if (!text.ok()) return text.status();
  if (!absl::StrContains(*text, "-----BEGIN") || !absl::StrContains(*text, marker)) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " ", path, ": not a PEM file holding a ", marker));
  }
  return text;
}

std::array<unsigned char, 32> Sha256(absl::string_view s) {
  std::array<unsigned char, 32> out{};
  SHA256(reinterpret_cast<const unsigned char*>(s.data()), s.size(), out.data());
  return out;
}

// Authenticates every call (certificate role or bearer token) and checks the method's roles.
class AuthProcessor final : public grpc::AuthMetadataProcessor {
 public:
  AuthProcessor(std::shared_ptr<const TokenStore> tokens,
                std::function<void(const std::string&, const char*)> decisions)
      : tokens_(std::move(tokens)), decisions_(std::move(decisions)) {}

  bool IsBlocking() const override { return false; }  // a hash and a table look-up

  grpc::Status Process(const InputMetadata& md, grpc::AuthContext* ctx, OutputMetadata* consumed,
                       OutputMetadata*) override {
    std::string method;
    if (auto it = md.find(":path"); it != md.end())
      method.assign(it->second.data(), it->second.size());
    if (IsOpenMethod(method)) return Decide(method, "open", grpc::Status::OK);

    std::optional<Caller> caller;
    if (auto it = md.find("authorization"); it != md.end()) {
      const absl::string_view value(it->second.data(), it->second.size());
      consumed->insert({std::string(it->first.data(), it->first.size()), std::string(value)});
      if (!absl::StartsWith(value, "Bearer ") || !tokens_) {
        return Decide(
            method, "unauthenticated",
            {grpc::StatusCode::UNAUTHENTICATED, "authorization: expected a bearer token"});
      }
      caller = tokens_->Find(value.substr(7));
      if (!caller) {
        return Decide(method, "unauthenticated",
                      {grpc::StatusCode::UNAUTHENTICATED, "invalid bearer token"});
      }
    } else {
      caller = FromCertificate(*ctx);
    }
    if (!caller) {
      return Decide(method, "unauthenticated",
                    {grpc::StatusCode::UNAUTHENTICATED,
                     "no client certificate with an ilot role and no bearer token"});
    }
    bool allowed = false;
    if (method == kReflectionMethod) {
      allowed = true;  // any authenticated caller may list the API
    } else if (auto roles = AllowedRoles(method)) {
      for (v1::Role r : *roles) allowed = allowed || r == caller->role;
    } else {
      return Decide(method, "permission_denied",
                    {grpc::StatusCode::PERMISSION_DENIED, "unknown method"});
    }
    if (!allowed) {
      return Decide(method, "permission_denied",
                    {grpc::StatusCode::PERMISSION_DENIED,
                     absl::StrCat("role ", RoleName(caller->role), " may not call ", method)});
    }
    ctx->AddProperty(kRoleProperty, RoleName(caller->role));
    ctx->AddProperty(kNameProperty, caller->name);
    return Decide(method, "ok", grpc::Status::OK);
  }

 private:
  static std::optional<Caller> FromCertificate(const grpc::AuthContext& ctx) {
    for (const auto& san : ctx.FindPropertyValues("x509_subject_alternative_name")) {
      const absl::string_view v(san.data(), san.size());
      if (!absl::StartsWith(v, kRoleSanPrefix)) continue;
      auto role = RoleFromName(v.substr(kRoleSanPrefix.size()));
      if (!role) return std::nullopt;
      Caller c{*role, ""};
      for (const auto& cn : ctx.FindPropertyValues("x509_common_name"))
        c.name.assign(cn.data(), cn.size());
      return c;
    }
    return std::nullopt;
  }

  grpc::Status Decide(const std::string& method, const char* result, grpc::Status st) {
    if (decisions_) decisions_(MethodLabel(method), result);
    return st;
  }

  std::shared_ptr<const TokenStore> tokens_;
  std::function<void(const std::string&, const char*)> decisions_;
};

// Adds the bearer token to every call of a channel (works on TLS and on local credentials,
// where gRPC's call credentials would refuse the security level).
class TokenInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit TokenInterceptor(const std::string* header) : header_(header) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->insert({"authorization", *header_});
    }
    methods->Proceed();
  }

 private:
  const std::string* header_;
};

class TokenInterceptorFactory final : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit TokenInterceptorFactory(const std::string& token) : header_("Bearer " + token) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo*) override {
    return new TokenInterceptor(&header_);
  }

 private:
  std::string header_;
};

}  // namespace

bool IsLoopbackAddress(absl::string_view address) {
  return absl::StartsWith(address, "127.") || absl::StartsWith(address, "localhost:") ||
         absl::StartsWith(address, "[::1]:") || absl::StartsWith(address, "ipv4:127.");
}

const char* Security::Usage() {
  return "--tls-dir DIR | --tls-ca F --tls-cert F --tls-key F | --insecure  [--tokens F] "
         "[--token-file F]";
}

absl::StatusOr<Security> Security::FromArgs(const cli::Args& args, const std::string& identity) {
  Security s;
  s.insecure = cli::HasFlag(args, "--insecure");
  const auto dir_flag = cli::Flag(args, "--tls-dir");
  const auto ca = cli::Flag(args, "--tls-ca");
  const auto cert = cli::Flag(args, "--tls-cert");
  const auto key = cli::Flag(args, "--tls-key");
  if (s.insecure && (dir_flag || ca || cert || key)) {
    return absl::InvalidArgumentError(
        "--insecure excludes --tls-dir, --tls-ca, --tls-cert, --tls-key");
  }
  if (!s.insecure) {
    std::string dir = dir_flag.value_or("");
    if (dir.empty()) {
      if (const char* env = std::getenv("ILOT_TLS_DIR"); env != nullptr) dir = env;
    }
    if (!dir.empty()) {
      s.ca_path = dir + "/ca.pem";
      s.cert_path = dir + "/" + identity + ".pem";
      s.key_path = dir + "/" + identity + ".key";
    }
    if (ca) s.ca_path = *ca;
    if (cert) s.cert_path = *cert;
    if (key) s.key_path = *key;
    if (s.cert_path.empty() != s.key_path.empty()) {
      return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
    }
    if (s.ca_path.empty()) {
      return absl::InvalidArgumentError(
          "TLS is required: give --tls-dir DIR (or ILOT_TLS_DIR; scripts/dev_certs.sh makes a "
          "development one), or --tls-ca, --tls-cert and --tls-key, or --insecure for a "
          "plaintext loopback-only development run");
    }
  }
  s.tokens_path = cli::FlagOr(args, "--tokens", "");
  s.token_path = cli::FlagOr(args, "--token-file", "");
  return s;
}

std::optional<v1::Role> RoleFromName(absl::string_view name) {
  if (name == "mes") return v1::ROLE_MES;
  if (name == "plc") return v1::ROLE_PLC;
  if (name == "ops") return v1::ROLE_OPS;
  if (name == "service") return v1::ROLE_SERVICE;
  if (name == "supervisor") return v1::ROLE_SUPERVISOR;
  return std::nullopt;
}

std::string RoleName(v1::Role role) {
  switch (role) {
    case v1::ROLE_MES:
      return "mes";
    case v1::ROLE_PLC:
      return "plc";
    case v1::ROLE_OPS:
      return "ops";
    case v1::ROLE_SERVICE:
      return "service";
    case v1::ROLE_SUPERVISOR:
      return "supervisor";
    default:
      return "none";
  }
}

absl::StatusOr<TokenStore> TokenStore::Parse(const std::string& text, const std::string& origin) {
  TokenStore store;
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_no;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    std::vector<absl::string_view> f = absl::StrSplit(line, ' ', absl::SkipEmpty());
    const auto bad = [&](const std::string& why) {
      return absl::InvalidArgumentError(absl::StrCat(origin, ":", line_no, ": ", why));
    };
    if (f.size() != 3) return bad("expected `<role> <name> sha256:<hex>`");
    auto role = RoleFromName(f[0]);
    if (!role) return bad(absl::StrCat("unknown role '", f[0], "' (mes, plc, ops, service)"));
    if (!absl::StartsWith(f[2], "sha256:") || f[2].size() != 7 + 64) {
      return bad("the token must be given as sha256:<64 hex digits>");
    }
    Entry e{{*role, std::string(f[1])}, {}};
    for (size_t i = 0; i < 32; ++i) {
      int v = 0;
      if (!absl::SimpleHexAtoi(f[2].substr(7 + 2 * i, 2), &v)) return bad("not hexadecimal");
      e.sha256[i] = static_cast<unsigned char>(v);
    }
    store.entries_.push_back(std::move(e));
  }
  return store;
}

absl::StatusOr<TokenStore> TokenStore::Load(const std::string& path) {
  auto text = ReadFile(path, "token file");
  if (!text.ok()) return text.status();
  return Parse(*text, path);
}

std::optional<Caller> TokenStore::Find(absl::string_view token) const {
  const auto h = Sha256(token);
  std::optional<Caller> found;
  for (const Entry& e : entries_) {  // every entry, no early exit: time does not tell which
    if (CRYPTO_memcmp(h.data(), e.sha256.data(), h.size()) == 0) found = e.caller;
  }
  return found;
}

bool IsOpenMethod(absl::string_view method) {
  for (auto m : kOpenMethods) {
    if (method == m) return true;
  }
  return false;
}

std::optional<std::vector<v1::Role>> AllowedRoles(absl::string_view method) {
  // "/ilot.v1.Service/Method" -> "ilot.v1.Service.Method"
  if (method.size() < 4 || method[0] != '/') return std::nullopt;
  std::string full(method.substr(1));
  const auto slash = full.find('/');
  if (slash == std::string::npos || full.find('/', slash + 1) != std::string::npos) {
    return std::nullopt;
  }
  full[slash] = '.';
  const auto* m = google::protobuf::DescriptorPool::generated_pool()->FindMethodByName(full);
  if (m == nullptr) return std::nullopt;
  std::vector<v1::Role> roles;
  const auto& opts = m->options();
  for (int i = 0; i < opts.ExtensionSize(v1::allow); ++i)
    roles.push_back(opts.GetExtension(v1::allow, i));
  return roles;
}

std::string MethodLabel(absl::string_view method) {
  if (IsOpenMethod(method) || method == kReflectionMethod || AllowedRoles(method)) {
    return std::string(method);
  }
  return "unknown";
}

v1::Role CallerRole(const grpc::ServerContext& ctx) {
  const auto auth = ctx.auth_context();
  if (!auth) return v1::ROLE_UNSPECIFIED;
  for (const auto& v : auth->FindPropertyValues(kRoleProperty)) {
    if (auto r = RoleFromName(absl::string_view(v.data(), v.size()))) return *r;
  }
  return v1::ROLE_UNSPECIFIED;
}

std::string CallerName(const grpc::ServerContext& ctx) {
  const auto auth = ctx.auth_context();
  if (!auth) return "";
  for (const auto& v : auth->FindPropertyValues(kNameProperty))
    return std::string(v.data(), v.size());
  return "";
}

absl::StatusOr<std::shared_ptr<const Credentials>> Credentials::Load(const Security& security) {
  auto c = std::make_shared<Credentials>();
  c->insecure_ = security.insecure;
  if (!security.insecure) {
    auto ca = ReadPem(security.ca_path, "--tls-ca", "CERTIFICATE");
    if (!ca.ok()) return ca.status();
    c->ca_pem_ = *std::move(ca);
    if (!security.cert_path.empty()) {  // a client may go without (it then sends a token)
      auto cert = ReadPem(security.cert_path, "--tls-cert", "CERTIFICATE");
      if (!cert.ok()) return cert.status();
      auto key = ReadPem(security.key_path, "--tls-key", "PRIVATE KEY");
      if (!key.ok()) return key.status();
      c->cert_pem_ = *std::move(cert);
      c->key_pem_ = *std::move(key);
    }
  }
  if (!security.tokens_path.empty()) {
    auto tokens = TokenStore::Load(security.tokens_path);
    if (!tokens.ok()) return tokens.status();
    c->tokens_ = std::make_shared<const TokenStore>(*std::move(tokens));
  }
  if (!security.token_path.empty()) {
    auto token = ReadFile(security.token_path, "--token-file");
    if (!token.ok()) return token.status();
    c->token_ = std::string(absl::StripAsciiWhitespace(*token));
    if (c->token_.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--token-file ", security.token_path, ": empty"));
    }
  }
  return std::shared_ptr<const Credentials>(std::move(c));
}

std::shared_ptr<grpc::ServerCredentials> Credentials::ServerCredentials(
    std::function<void(const std::string&, const char*)> decisions) const {
  std::shared_ptr<grpc::ServerCredentials> creds;
  if (insecure_) {
    creds = grpc::experimental::LocalServerCredentials(LOCAL_TCP);
  } else {
    grpc::SslServerCredentialsOptions o(GRPC_SSL_REQUEST_CLIENT_CERTIFICATE_AND_VERIFY);
    o.pem_root_certs = ca_pem_;
    o.pem_key_cert_pairs.push_back({key_pem_, cert_pem_});
    creds = grpc::SslServerCredentials(o);
  }
  creds->SetAuthMetadataProcessor(std::make_shared<AuthProcessor>(tokens_, std::move(decisions)));
  return creds;
}

std::shared_ptr<grpc::Channel> Credentials::Channel(const std::string& address,
                                                    int max_receive_message_bytes) const {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(max_receive_message_bytes);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 20000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (insecure_) {
    creds = grpc::experimental::LocalCredentials(LOCAL_TCP);
  } else {
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = ca_pem_;
    if (!cert_pem_.empty()) {
      o.pem_private_key = key_pem_;
      o.pem_cert_chain = cert_pem_;
    }
    creds = grpc::SslCredentials(o);
  }
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> factories;
  if (!token_.empty()) factories.push_back(std::make_unique<TokenInterceptorFactory>(token_));
  return grpc::experimental::CreateCustomChannelWithInterceptors(address, creds, args,
                                                                 std::move(factories));
}

}  // namespace ilot::rpc
