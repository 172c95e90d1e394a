// Transport security and roles on real service processes: TLS is required, only the safety
// monitor (role supervisor) and ops command the robot controller, a caller without credentials is
// refused, a blocked start-up stops on SIGTERM.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>

#include "ilot/v1/controller.grpc.pb.h"
#include "ilot/v1/lut.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::seconds;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(Security, AServiceWithoutTlsOrInsecureRefusesToStart) {
  const std::string err = testing::FreshTempDir("security_notls") + "/stderr.log";
  util::SpawnOptions o;
  o.err = util::Stream::kFile;
  o.err_path = err;
  auto p = util::Subprocess::Spawn(
      {ILOT_BIN_DIR "/lut-job", "--cache", testing::FreshTempDir("security_notls_cache"),
       "--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0"},
      o);
  ASSERT_TRUE(p.ok()) << p.status();
  const util::ExitStatus st = p->Wait();
  EXPECT_TRUE(st.exited() && st.exit_code() != 0) << st.ToString();
  EXPECT_NE(Slurp(err).find("TLS is required"), std::string::npos) << Slurp(err);
}

TEST(Security, OnlyTheSupervisorAndOpsCommandTheController) {
  testing::ServiceProcess sim(ILOT_BIN_DIR "/ilot-sim",
                              {"--scenario", "scenarios/scara-table.yaml"});
  ASSERT_TRUE(sim.Start()) << sim.log();
  auto call = [&](const std::string& identity, bool engaged) {
    auto stub = v1::ControllerService::NewStub(testing::Channel(sim.address(), identity));
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(10));
    v1::ProtectiveStopRequest req;
    req.set_engaged(engaged);
    v1::ControllerState state;
    return stub->ProtectiveStop(&ctx, req, &state);
  };
  // Only the supervisor (the safety monitor) and ops command the controller: another service or
  // the MES may neither stop nor release the robot.
  EXPECT_TRUE(call("safety-monitor", true).ok());
  EXPECT_TRUE(call("safety-monitor", false).ok());
  EXPECT_TRUE(call("safety-monitor", true).ok());
  EXPECT_EQ(call("planning", false).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(call("planning", true).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(call("mes", true).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(call("mes", false).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(call("ops", false).ok());
  // Without a client certificate or token: unauthenticated, and counted.
  rpc::Security anonymous;
  anonymous.ca_path = testing::TlsDir() + "/ca.pem";
  auto creds = rpc::Credentials::Load(anonymous);
  ASSERT_TRUE(creds.ok()) << creds.status();
  auto stub = v1::ControllerService::NewStub(rpc::MakeChannel(sim.address(), **creds));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(10));
  v1::ControllerState state;
  EXPECT_EQ(stub->GetState(&ctx, {}, &state).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  const std::string metrics = testing::HttpGet(sim.metrics_port(), "/metrics");
  EXPECT_NE(metrics.find("result=\"unauthenticated\""), std::string::npos);
  EXPECT_NE(metrics.find("result=\"permission_denied\""), std::string::npos);
  EXPECT_EQ(sim.Stop(SIGTERM), 0);
}

TEST(Security, ABlockedStartUpStopsOnSigterm) {
  // A FIFO as the scenario: reading a text file from a pipe is allowed (`--scenario <(...)`), so
  // opening it blocks until a writer comes, which never happens.
  const std::string fifo = testing::FreshTempDir("security_fifo") + "/scenario";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  util::SpawnOptions o;
  o.err = util::Stream::kNull;
  auto p = util::Subprocess::Spawn({ILOT_BIN_DIR "/perception", "--scenario", fifo, "--listen",
                                    "127.0.0.1:0", "--tls-dir", testing::TlsDir()},
                                   o);
  ASSERT_TRUE(p.ok()) << p.status();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let it block in open()
  EXPECT_FALSE(p->TryWait());
  ASSERT_TRUE(p->Kill(SIGTERM));
  const util::ExitStatus st = p->Wait();
  EXPECT_TRUE(st.exited()) << st.ToString();
  EXPECT_EQ(st.exit_code(), 128 + SIGTERM) << st.ToString();
}

// A LUT is memory-mapped: a FIFO (or a directory) as --lut is refused at once, saying what it
// is, instead of blocking the start-up in open().
TEST(Security, AFifoAsTheLutIsRefusedAtOnce) {
  const std::string fifo = testing::FreshTempDir("security_lut_fifo") + "/lut";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string log = testing::FreshTempDir("security_lut_fifo_log") + "/err";
  util::SpawnOptions o;
  o.err = util::Stream::kFile;
  o.err_path = log;
  auto p = util::Subprocess::Spawn({ILOT_BIN_DIR "/cspace", "--lut", fifo, "--listen",
                                    "127.0.0.1:0", "--tls-dir", testing::TlsDir()},
                                   o);
  ASSERT_TRUE(p.ok()) << p.status();
  const util::ExitStatus st = p->Wait();  // returns: nothing blocks
  EXPECT_TRUE(st.exited()) << st.ToString();
  EXPECT_EQ(st.exit_code(), 1) << st.ToString();
  std::ifstream in(log);
  const std::string err((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
}

}  // namespace
}  // namespace ilot
