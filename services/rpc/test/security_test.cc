// Transport security and roles of services/rpc: token files, the role table read from the
// protos, and a real server (mutual TLS and loopback plaintext) answering callers of each role.
#include "ilot/rpc/security.h"

#include <grpcpp/generic/generic_stub.h>
#include <gtest/gtest.h>
#include <openssl/sha.h>

#include <cstdlib>
#include <fstream>
#include <future>

#include "ilot/rpc/server.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/lut.grpc.pb.h"

namespace ilot::rpc {
namespace {

std::string Hex(std::string_view token) {
  unsigned char h[32];
  SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(), h);
  static const char* d = "0123456789abcdef";
  std::string s;
  for (unsigned char c : h) {
    s += d[c >> 4];
    s += d[c & 15];
  }
  return s;
}

TEST(TokenStore, FindsEachTokenAndNothingElse) {
  auto dut = TokenStore::Parse("# comment\nops alice sha256:" + Hex("secret-ops") +
                                   "\n\nmes line-mes sha256:" + Hex("secret-mes") + "\n",
                               "tokens");
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_EQ(dut->size(), 2u);
  auto ops = dut->Find("secret-ops");
  ASSERT_TRUE(ops.has_value());
  EXPECT_EQ(ops->role, v1::ROLE_OPS);
  EXPECT_EQ(ops->name, "alice");
  EXPECT_EQ(dut->Find("secret-mes")->role, v1::ROLE_MES);
  EXPECT_FALSE(dut->Find("secret-op").has_value());
  EXPECT_FALSE(dut->Find("").has_value());
}

TEST(TokenStore, RejectsBadLinesNamingTheLine) {
  const std::string h = Hex("x");
  for (const auto& [text, what] : std::vector<std::pair<std::string, std::string>>{
           {"ops alice\n", "tokens:1: expected"},
           {"\nroot alice sha256:" + h, "tokens:2: unknown role 'root'"},
           {"ops alice md5:" + h, "tokens:1: the token must be given as sha256"},
           {"ops alice sha256:" + h.substr(1), "tokens:1: the token must be given"},
           {"ops alice sha256:" + std::string(64, 'z'), "tokens:1: not hexadecimal"}}) {
    auto dut = TokenStore::Parse(text, "tokens");
    ASSERT_FALSE(dut.ok()) << text;
    EXPECT_NE(dut.status().message().find(what), std::string::npos) << dut.status();
  }
}

TEST(AccessTable, ComesFromTheProtoOptions) {
  auto build = AllowedRoles("/ilot.v1.LutJobService/SubmitBuild");
  ASSERT_TRUE(build.has_value());
  EXPECT_EQ(*build, std::vector<v1::Role>{v1::ROLE_OPS});
  auto project = AllowedRoles("/ilot.v1.CSpaceService/Project");
  ASSERT_TRUE(project.has_value());
  EXPECT_NE(std::find(project->begin(), project->end(), v1::ROLE_SERVICE), project->end());
  EXPECT_FALSE(AllowedRoles("/ilot.v1.CSpaceService/Nope").has_value());
  EXPECT_FALSE(AllowedRoles("ilot.v1.CSpaceService/Project").has_value());
  EXPECT_FALSE(AllowedRoles("/a/b/c").has_value());
  EXPECT_TRUE(IsOpenMethod("/grpc.health.v1.Health/Check"));
  EXPECT_FALSE(IsOpenMethod("/ilot.v1.CSpaceService/GetInfo"));
  EXPECT_EQ(MethodLabel("/ilot.v1.CSpaceService/GetInfo"), "/ilot.v1.CSpaceService/GetInfo");
  EXPECT_EQ(MethodLabel("/bogus.Service/" + std::string(1000, 'x')), "unknown");
}

TEST(Security, FromArgsNeedsTlsOrInsecure) {
  ::unsetenv("ILOT_TLS_DIR");
  auto none = Security::FromArgs({}, "cspace");
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("TLS is required"), std::string::npos);
  auto both = Security::FromArgs({"--insecure", "--tls-dir", "/x"}, "cspace");
  EXPECT_FALSE(both.ok());
  auto dir = Security::FromArgs({"--tls-dir", "/certs"}, "cspace");
  ASSERT_TRUE(dir.ok());
  EXPECT_EQ(dir->ca_path, "/certs/ca.pem");
  EXPECT_EQ(dir->cert_path, "/certs/cspace.pem");
  EXPECT_EQ(dir->key_path, "/certs/cspace.key");
  EXPECT_FALSE(Security::FromArgs({"--tls-ca", "/ca.pem", "--tls-cert", "/c.pem"}, "x").ok());
  auto over = Security::FromArgs({"--tls-dir", "/certs", "--tls-key", "/k.pem"}, "cspace");
  ASSERT_TRUE(over.ok());
  EXPECT_EQ(over->key_path, "/k.pem");
  auto missing = Credentials::Load(*dir);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("/certs/ca.pem: no such file"), std::string::npos);
  Security notpem;
  notpem.ca_path = notpem.cert_path = notpem.key_path = "/proc/self/cmdline";
  EXPECT_FALSE(Credentials::Load(notpem).ok());
  Security dirpath;
  dirpath.ca_path = dirpath.cert_path = dirpath.key_path = "/tmp";
  auto d = Credentials::Load(dirpath);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("not a regular file"), std::string::npos);
}

TEST(Server, InsecureListensOnLoopbackOnly) {
  auto o = ServerOptions::FromArgs(ports::kCSpace, {"--insecure", "--listen", "0.0.0.0:0"});
  ASSERT_FALSE(o.status.ok());
  EXPECT_NE(o.status.message().find("loopback only"), std::string::npos);
}

// A real CSpaceService and LutJobService whose handlers answer OK and record the caller's role.
class InfoService final : public v1::CSpaceService::Service {
 public:
  grpc::Status GetInfo(grpc::ServerContext* ctx, const v1::GetCSpaceInfoRequest*,
                       v1::CSpaceInfo* resp) override {
    resp->set_robot(RoleName(CallerRole(*ctx)) + "/" + CallerName(*ctx));
    return grpc::Status::OK;
  }
};
class BuildService final : public v1::LutJobService::Service {
 public:
  grpc::Status SubmitBuild(grpc::ServerContext*, const v1::SubmitBuildRequest*,
                           v1::SubmitBuildResponse* resp) override {
    resp->set_job_id("built");
    return grpc::Status::OK;
  }
};

class SecureServer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir() + "/ilot_security_test_certs";
    const std::string cmd = "bash scripts/dev_certs.sh " + dir_ + " >/dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
  }
  std::unique_ptr<Server> Start(const cli::Args& flags) {
    cli::Args args = {"--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0"};
    args.insert(args.end(), flags.begin(), flags.end());
    auto o = ServerOptions::FromArgs(ports::kCSpace, args);
    EXPECT_TRUE(o.status.ok()) << o.status;
    auto s = Server::Start(o, {&info_, &build_});
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? *std::move(s) : nullptr;
  }
  static std::shared_ptr<const Credentials> Client(const cli::Args& args, const std::string& id) {
    auto sec = Security::FromArgs(args, id);
    EXPECT_TRUE(sec.ok()) << sec.status();
    auto c = Credentials::Load(*sec);
    EXPECT_TRUE(c.ok()) << c.status();
    return *c;
  }
  static grpc::Status GetInfo(const std::shared_ptr<grpc::Channel>& ch,
                              std::string* who = nullptr) {
    auto stub = v1::CSpaceService::NewStub(ch);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    v1::CSpaceInfo info;
    auto st = stub->GetInfo(&ctx, {}, &info);
    if (who) *who = info.robot();
    return st;
  }
  static grpc::Status Build(const std::shared_ptr<grpc::Channel>& ch) {
    auto stub = v1::LutJobService::NewStub(ch);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    v1::SubmitBuildResponse resp;
    return stub->SubmitBuild(&ctx, {}, &resp);
  }
  static inline std::string dir_;
  InfoService info_;
  BuildService build_;
};

TEST_F(SecureServer, MutualTlsRolesFromCertificates) {
  auto server = Start({"--tls-dir", dir_, "--tokens", dir_ + "/tokens"});
  ASSERT_TRUE(server);
  const std::string addr = server->address();
  std::string who;
  EXPECT_TRUE(GetInfo(Client({"--tls-dir", dir_}, "planning")->Channel(addr), &who).ok());
  EXPECT_EQ(who, "service/planning");
  EXPECT_TRUE(GetInfo(Client({"--tls-dir", dir_}, "ops")->Channel(addr), &who).ok());
  EXPECT_EQ(who, "ops/ops");
  // Only ops may build LUTs; mes may not even read the C-space.
  EXPECT_TRUE(Build(Client({"--tls-dir", dir_}, "ops")->Channel(addr)).ok());
  const auto denied = Build(Client({"--tls-dir", dir_}, "planning")->Channel(addr));
  EXPECT_EQ(denied.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(denied.error_message().find("role service may not call"), std::string::npos);
  EXPECT_EQ(GetInfo(Client({"--tls-dir", dir_}, "mes")->Channel(addr)).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  // A bearer token instead of a certificate role; a wrong token is UNAUTHENTICATED.
  auto token = Client({"--tls-dir", dir_, "--token-file", dir_ + "/token-ops"}, "mes");
  EXPECT_TRUE(Build(token->Channel(addr)).ok());
  { std::ofstream(dir_ + "/token-wrong") << "not-a-token\n"; }
  auto wrong = Client({"--tls-dir", dir_, "--token-file", dir_ + "/token-wrong"}, "ops");
  EXPECT_EQ(Build(wrong->Channel(addr)).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  // A plaintext client does not get through the TLS handshake.
  auto plain = Client({"--insecure"}, "ops");
  EXPECT_EQ(GetInfo(plain->Channel(addr)).error_code(), grpc::StatusCode::UNAVAILABLE);
  // Decisions are counted with bounded labels (method, result, service).
  const std::string metrics = [&] {
    std::string text;
    for (const auto& fam : server->registry().Collect()) {
      if (fam.name != "ilot_rpc_auth_total") continue;
      for (const auto& m : fam.metric) {
        for (const auto& l : m.label) text += l.value + ",";
        text += std::to_string(static_cast<int>(m.counter.value)) + "\n";
      }
    }
    return text;
  }();
  EXPECT_NE(metrics.find("/ilot.v1.LutJobService/SubmitBuild,permission_denied,cspace,1"),
            std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find("/ilot.v1.LutJobService/SubmitBuild,unauthenticated,cspace,1"),
            std::string::npos)
      << metrics;
}

// grpc.health.v1.Health/Check by hand (the health client proto would clash with the server's
// own in one binary): request field 1 = service name; response field 1 = status (1 SERVING).
int HealthStatus(const std::shared_ptr<grpc::Channel>& ch, const std::string& service) {
  grpc::GenericStub stub(ch);
  std::string req = "\x0a" + std::string(1, static_cast<char>(service.size())) + service;
  grpc::Slice slice(req);
  grpc::ByteBuffer request(&slice, 1), response;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status st) { done.set_value(std::move(st)); });
  const grpc::Status st = done.get_future().get();
  if (!st.ok()) return -static_cast<int>(st.error_code());
  std::vector<grpc::Slice> slices;
  if (!response.Dump(&slices).ok()) return -100;
  std::string bytes;
  for (const auto& sl : slices) bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  return bytes.size() == 2 && bytes[0] == 0x08 ? bytes[1] : 0;
}

TEST_F(SecureServer, HealthIsOpenAndNamesEveryService) {
  auto server = Start({"--tls-dir", dir_});
  ASSERT_TRUE(server);
  // No client certificate, no token: health still answers, for the server and each service.
  auto anonymous = Client({"--tls-ca", dir_ + "/ca.pem"}, "ops");
  EXPECT_EQ(HealthStatus(anonymous->Channel(server->address()), ""), 1);
  EXPECT_EQ(HealthStatus(anonymous->Channel(server->address()), "ilot.v1.CSpaceService"), 1);
  EXPECT_EQ(HealthStatus(anonymous->Channel(server->address()), "ilot.v1.LutJobService"), 1);
  EXPECT_EQ(HealthStatus(anonymous->Channel(server->address()), "ilot.v1.Nope"),
            -static_cast<int>(grpc::StatusCode::NOT_FOUND));
  server->SetServing(false);
  EXPECT_EQ(HealthStatus(anonymous->Channel(server->address()), "ilot.v1.CSpaceService"), 2);
  EXPECT_EQ(GetInfo(anonymous->Channel(server->address())).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
}

TEST_F(SecureServer, InsecureLoopbackIdentifiesByTokenOnly) {
  auto server = Start({"--insecure", "--tokens", dir_ + "/tokens"});
  ASSERT_TRUE(server);
  const std::string addr = server->address();
  EXPECT_EQ(GetInfo(Client({"--insecure"}, "ops")->Channel(addr)).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  std::string who;
  auto ops = Client({"--insecure", "--token-file", dir_ + "/token-ops"}, "ops");
  EXPECT_TRUE(GetInfo(ops->Channel(addr), &who).ok());
  EXPECT_EQ(who, "ops/dev-ops");
  auto mes = Client({"--insecure", "--token-file", dir_ + "/token-mes"}, "mes");
  EXPECT_EQ(Build(mes->Channel(addr)).error_code(), grpc::StatusCode::PERMISSION_DENIED);
}

}  // namespace
}  // namespace ilot::rpc
