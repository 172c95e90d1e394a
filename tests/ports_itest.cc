// Ports: a second server on a taken port fails start-up with a message naming the address (gRPC's
// SO_REUSEPORT is off), and the first one keeps serving every call.
#include <gtest/gtest.h>

#include <filesystem>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/subprocess.h"
#include "service_process.h"

namespace ilot {
namespace {

TEST(Ports, ASecondServerOnATakenPortExitsNonZeroNamingTheAddress) {
  testing::ServiceProcess first(ILOT_BIN_DIR "/lut-job",
                                {"--cache", testing::FreshTempDir("ports_first")});
  ASSERT_TRUE(first.Start()) << first.log();

  const std::string err = testing::FreshTempDir("ports_second") + "/stderr.log";
  util::SpawnOptions o;
  o.err = util::Stream::kFile;
  o.err_path = err;
  auto second = util::Subprocess::Spawn(
      {ILOT_BIN_DIR "/lut-job", "--cache", testing::FreshTempDir("ports_second_cache"), "--listen",
       first.address(), "--metrics-listen", "127.0.0.1:0", "--tls-dir", testing::TlsDir()},
      o);
  ASSERT_TRUE(second.ok()) << second.status();
  const util::ExitStatus st = second->Wait();
  EXPECT_TRUE(st.exited()) << st.ToString();
  EXPECT_EQ(st.exit_code(), 1);  // lut-job: the server could not start
  std::ifstream in(err);
  const std::string log((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(log.find("lut-job: cannot listen on " + first.address()), std::string::npos) << log;

  // Every call still reaches the first server.
  auto health = ::grpc::health::v1::Health::NewStub(testing::Channel(first.address()));
  for (int i = 0; i < 10; ++i) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(5));
    ::grpc::health::v1::HealthCheckResponse resp;
    ASSERT_TRUE(health->Check(&ctx, {}, &resp).ok());
    EXPECT_EQ(resp.status(), ::grpc::health::v1::HealthCheckResponse::SERVING);
  }
  EXPECT_EQ(first.Stop(SIGTERM), 0);
}

TEST(Ports, TheTableNamesEveryServiceWithItsOwnLoopbackDefaults) {
  ASSERT_EQ(rpc::ports::kAll.size(), 7u);
  EXPECT_EQ(rpc::ports::ResolveAddress("mission"), "127.0.0.1:50067");
  EXPECT_EQ(rpc::ports::kPerception.listen(), "127.0.0.1:50065");
  EXPECT_EQ(rpc::ports::kSafetyMonitor.listen(), "127.0.0.1:50066");
  EXPECT_EQ(rpc::ports::kSafetyMonitor.metrics_listen(), "127.0.0.1:9466");
  EXPECT_EQ(rpc::ports::ResolveAddress("safety-monitor"), "127.0.0.1:50066");
  EXPECT_NE(rpc::ports::kPerception.grpc, rpc::ports::kPlanning.grpc);
  EXPECT_EQ(rpc::ports::ResolveAddress("lut-job"), "127.0.0.1:50061");
  EXPECT_EQ(rpc::ports::ResolveAddress("10.0.0.5:7000"), "10.0.0.5:7000");
  EXPECT_FALSE(rpc::ports::Find("nope").has_value());
}

}  // namespace
}  // namespace ilot
