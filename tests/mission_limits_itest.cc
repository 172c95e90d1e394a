// The mission service's per-caller submission rate limit (services/rpc/README.md, Limits), on a
// mission service alone (no cell: missions stay queued): a caller's burst passes, the next
// Submit is RESOURCE_EXHAUSTED with a message naming the caller and the limit, another caller
// has a bucket of its own, the bucket refills at the configured rate, and every refusal is
// counted in ilot_mission_submits_total{result="rate_limited"}. Bad flag values fail start-up.
#include <gtest/gtest.h>

#include <thread>

#include "ilot/rpc/client.h"
#include "ilot/util/subprocess.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
constexpr char kScenario[] = "scenarios/scara-table.yaml";

grpc::Status Submit(v1::MissionService::Stub& stub, int n) {
  v1::SubmitMissionRequest req;
  auto* t = req.add_tasks();
  t->mutable_pick()->set_station("pick");
  t->mutable_place()->set_station("place");
  req.set_description("rate limit " + std::to_string(n));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(5));
  v1::SubmitMissionResponse resp;
  return stub.Submit(&ctx, req, &resp);
}

double Metric(const std::string& text, const std::string& series) {
  const auto at = text.find(series + " ");
  return at == std::string::npos ? -1 : std::stod(text.substr(at + series.size() + 1));
}

TEST(MissionLimits, SubmissionRateLimitPerCaller) {
  const std::string dir = testing::FreshTempDir("mission_limits_itest");
  testing::CellConfig config;
  config.scenario = kScenario;
  config.db = dir + "/cell.db";
  config.sim = false;
  config.perception = false;
  config.cspace = false;
  config.planning = false;
  config.safety_monitor = false;
  config.safety_address = "127.0.0.1:1";
  config.mission_args = {"--submit-rate-per-s", "2", "--submit-burst", "3"};
  testing::CellProcesses cell(config);
  ASSERT_TRUE(cell.Start()) << cell.Logs();
  auto mes = v1::MissionService::NewStub(testing::Channel(cell.mission->address(), "mes"));
  auto ops = v1::MissionService::NewStub(testing::Channel(cell.mission->address(), "ops"));

  // The burst: 3 at once (a refill of 2/s adds at most a token while they run).
  int accepted = 0;
  grpc::Status refused;
  for (int i = 0; i < 6; ++i) {
    const grpc::Status st = Submit(*mes, i);
    if (st.ok()) {
      ++accepted;
    } else {
      refused = st;
      break;
    }
  }
  EXPECT_GE(accepted, 3);
  EXPECT_LE(accepted, 4);
  ASSERT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << refused.error_message();
  EXPECT_NE(refused.error_message().find("submission rate limit"), std::string::npos);
  EXPECT_NE(refused.error_message().find("'mes'"), std::string::npos) << refused.error_message();
  EXPECT_NE(refused.error_message().find("retry in"), std::string::npos);
  // Another caller is not starved by mes's flood.
  EXPECT_TRUE(Submit(*ops, 100).ok());
  // 2/s: a token back within 0.5 s (plus slack for a loaded machine).
  std::this_thread::sleep_for(milliseconds(700));
  EXPECT_TRUE(Submit(*mes, 101).ok());

  const std::string metrics = testing::HttpGet(cell.mission->metrics_port(), "/metrics");
  EXPECT_GE(Metric(metrics, "ilot_mission_submits_total{result=\"rate_limited\"}"), 1) << metrics;
  EXPECT_EQ(Metric(metrics, "ilot_mission_submits_total{result=\"created\"}"), accepted + 2)
      << metrics;
}

TEST(MissionLimits, BadRateFlagsFailStartUpNamingTheFlag) {
  for (const auto& [flag, value] :
       std::vector<std::pair<std::string, std::string>>{{"--submit-rate-per-s", "0"},
                                                        {"--submit-rate-per-s", "abc"},
                                                        {"--submit-burst", "0.5"},
                                                        {"--submit-burst", "nan"}}) {
    util::SpawnOptions o;
    o.err = util::Stream::kFile;
    o.err_path = testing::FreshTempDir("mission_limits_flags") + "/err";
    auto p = util::Subprocess::Spawn({ILOT_BIN_DIR "/mission", "--scenario", kScenario, "--db",
                                      "/nonexistent/x.db", flag, value, "--insecure"},
                                     o);
    ASSERT_TRUE(p.ok()) << p.status();
    EXPECT_EQ(p->Wait().exit_code(), 2) << flag << " " << value;
    std::ifstream in(o.err_path);
    const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(err.find(flag), std::string::npos) << err;
  }
}

}  // namespace
}  // namespace ilot
