// LatestStream's slow-reader policy through a real server: a reader that stops reading while
// the service publishes 50 MB of values gets only a bounded part of them when it reads again
// (what gRPC's transport buffers plus the one latest value), and the last it gets is the newest
// one: nothing is queued per reader beyond that.
#include "ilot/rpc/latest_stream.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <thread>

#include "ilot/rpc/client.h"
#include "ilot/rpc/server.h"
#include "ilot/v1/safety.grpc.pb.h"

namespace ilot::rpc {
namespace {

class RiskOnly final : public v1::SafetyMonitorService::Service {
 public:
  grpc::Status Risk(grpc::ServerContext* ctx, const v1::SubscribeRiskRequest*,
                    grpc::ServerWriter<v1::RiskSample>* writer) override {
    auto sub = stream.Subscribe();
    subscribed = true;
    return stream.Serve(ctx, writer, std::move(sub));
  }
  LatestStream<v1::RiskSample> stream;
  std::atomic<bool> subscribed{false};
};

v1::RiskSample Sample(uint64_t seq) {
  v1::RiskSample s;
  s.mutable_header()->set_sequence(seq);
  s.add_points()->set_name(std::string(10'000, 'p'));  // 10 KB a value
  return s;
}

TEST(LatestStream, ASlowReaderGetsTheLatestValueNotABacklog) {
  const std::string dir = ::testing::TempDir() + "/ilot_latest_stream_test_certs";
  ASSERT_EQ(std::system(("bash scripts/dev_certs.sh " + dir + " >/dev/null").c_str()), 0);
  auto o = ServerOptions::FromArgs(
      ports::kSafetyMonitor, {"--listen", "127.0.0.1:0", "--metrics-listen", "", "--tls-dir", dir});
  ASSERT_TRUE(o.status.ok()) << o.status;
  RiskOnly impl;
  auto server = Server::Start(o, {&impl});
  ASSERT_TRUE(server.ok()) << server.status();
  auto sec = Security::FromArgs({"--tls-dir", dir}, "ops");
  ASSERT_TRUE(sec.ok());
  auto creds = Credentials::Load(*sec);
  ASSERT_TRUE(creds.ok());
  auto stub = v1::SafetyMonitorService::NewStub(MakeChannel((*server)->address(), **creds));

  grpc::ClientContext ctx;
  SetDeadline(ctx, std::chrono::seconds(60));
  auto reader = stub->Risk(&ctx, {});
  for (int i = 0; i < 500 && !impl.subscribed; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(impl.subscribed);
  constexpr uint64_t kValues = 5000;  // 50 MB while the reader does not read
  for (uint64_t seq = 1; seq <= kValues; ++seq) impl.stream.Publish(Sample(seq));
  // The reader wakes up: it reads until the newest value.
  v1::RiskSample s;
  uint64_t got = 0, last = 0;
  while (last < kValues && reader->Read(&s)) {
    ++got;
    EXPECT_GT(s.header().sequence(), last);  // in order, never twice
    last = s.header().sequence();
  }
  EXPECT_EQ(last, kValues) << "the newest value was not delivered";
  EXPECT_LT(got, kValues / 4) << "a stalled reader was handed a backlog";
  std::printf("{\"published\": %llu, \"read_by_the_slow_reader\": %llu}\n",
              static_cast<unsigned long long>(kValues), static_cast<unsigned long long>(got));
  ctx.TryCancel();
  reader->Finish();
  impl.stream.Close();
  (*server)->Shutdown(std::chrono::milliseconds(200));
}

}  // namespace
}  // namespace ilot::rpc
