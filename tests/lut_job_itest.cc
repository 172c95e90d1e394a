// lut-job as a real process: builds, cache hits, shared identical builds, bad input, health,
// reflection, metrics, restart with the cache kept, and a crash mid-build leaving nothing usable.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <sstream>

#include "grpc/health/v1/health.grpc.pb.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "ilot/lut/lut_file.h"
#include "ilot/rpc/client.h"
#include "ilot/v1/lut.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

namespace fs = std::filesystem;
using testing::HttpGet;
using testing::ServiceProcess;

std::string Read(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string CacheDir(const std::string& name) { return testing::FreshTempDir("lutjob_" + name); }

v1::SubmitBuildRequest ScaraRequest(double cell = 0.05) {
  v1::SubmitBuildRequest req;
  req.set_robot_yaml(Read("robots/abb-irb910sc-2d.yaml"));
  auto* g = req.mutable_grid();
  g->mutable_origin_m()->set_x(-0.6);
  g->mutable_origin_m()->set_y(-0.6);
  g->mutable_origin_m()->set_z(-0.2);
  g->set_cell_m(cell);
  const uint32_t n = static_cast<uint32_t>(std::lround(1.2 / cell));
  g->set_nx(n);
  g->set_ny(n);
  g->set_nz(static_cast<uint32_t>(std::lround(0.4 / cell)));
  req.set_shards(3);
  return req;
}

v1::SubmitBuildResponse Submit(v1::LutJobService::Stub& stub, const v1::SubmitBuildRequest& req,
                               grpc::Status* status = nullptr) {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::seconds(30));
  v1::SubmitBuildResponse resp;
  const auto s = stub.SubmitBuild(&ctx, req, &resp);
  if (status != nullptr) *status = s;
  return resp;
}

v1::JobProgress WaitDone(v1::LutJobService::Stub& stub, const std::string& job,
                         int* updates = nullptr) {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::minutes(5));
  v1::WatchJobRequest req;
  req.set_job_id(job);
  auto reader = stub.WatchJob(&ctx, req);
  v1::JobProgress p, last;
  int n = 0;
  while (reader->Read(&p)) {
    last = p;
    ++n;
  }
  EXPECT_TRUE(reader->Finish().ok());
  if (updates != nullptr) *updates = n;
  return last;
}

TEST(LutJob, BuildsCachesSharesAndSurvivesRestart) {
  const std::string cache = CacheDir("main");
  ServiceProcess svc(ILOT_BIN_DIR "/lut-job", {"--cache", cache});
  ASSERT_TRUE(svc.Start()) << svc.log();
  auto stub = v1::LutJobService::NewStub(testing::Channel(svc.address()));

  // Two identical concurrent requests share one build.
  const auto req = ScaraRequest();
  const auto first = Submit(*stub, req);
  const auto second = Submit(*stub, req);
  ASSERT_FALSE(first.job_id().empty());
  EXPECT_FALSE(first.cached());
  EXPECT_TRUE(second.joined());
  EXPECT_EQ(first.job_id(), second.job_id());
  int updates = 0;
  const auto done = WaitDone(*stub, first.job_id(), &updates);
  ASSERT_EQ(done.state(), v1::JobProgress::STATE_DONE) << done.error();
  EXPECT_GE(updates, 2);
  EXPECT_DOUBLE_EQ(done.fraction(), 1.0);

  // The cached file is the very LUT a local build makes (same content hash, same bytes).
  auto robot = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  ASSERT_TRUE(robot.ok());
  lut::BuildOptions o;
  o.grid = {{-0.6, -0.6, -0.2}, 0.05, {24, 24, 8}};
  const std::string local = cache + "/../local_" + std::to_string(::getpid()) + ".lut";
  ASSERT_TRUE(lut::BuildLut(*robot, o, local).ok());
  EXPECT_EQ(done.content_hash(), lut::ContentHashHex(*robot, o.grid, {}));
  EXPECT_EQ(Read(done.lut().path()), Read(local));
  fs::remove(local);

  // Asked again: answered from the cache at once.
  const auto again = Submit(*stub, req);
  EXPECT_TRUE(again.cached());
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(30));
    v1::GetJobRequest g;
    g.set_job_id(again.job_id());
    v1::JobProgress p;
    ASSERT_TRUE(stub->GetJob(&ctx, g, &p).ok());
    EXPECT_EQ(p.state(), v1::JobProgress::STATE_DONE);
  }

  // Health, reflection and metrics.
  auto channel = testing::Channel(svc.address());
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(30));
    ::grpc::health::v1::HealthCheckResponse h;
    ASSERT_TRUE(::grpc::health::v1::Health::NewStub(channel)->Check(&ctx, {}, &h).ok());
    EXPECT_EQ(h.status(), ::grpc::health::v1::HealthCheckResponse::SERVING);
  }
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(30));
    auto stream =
        ::grpc::reflection::v1alpha::ServerReflection::NewStub(channel)->ServerReflectionInfo(&ctx);
    ::grpc::reflection::v1alpha::ServerReflectionRequest r;
    r.set_list_services("*");
    stream->Write(r);
    stream->WritesDone();
    ::grpc::reflection::v1alpha::ServerReflectionResponse resp;
    std::vector<std::string> names;
    while (stream->Read(&resp)) {
      for (const auto& s : resp.list_services_response().service()) names.push_back(s.name());
    }
    EXPECT_TRUE(stream->Finish().ok());
    EXPECT_NE(std::find(names.begin(), names.end(), "ilot.v1.LutJobService"), names.end());
  }
  const std::string metrics = HttpGet(svc.metrics_port(), "/metrics");
  EXPECT_NE(metrics.find("ilot_rpc_total{"), std::string::npos) << metrics.substr(0, 300);
  EXPECT_NE(metrics.find("ilot_lut_cache_hits_total 1"), std::string::npos);

  // Bad input: a clear error, nothing started.
  {
    auto bad = req;
    bad.set_robot_yaml("name: x\njoints: []\n");
    grpc::Status st;
    Submit(*stub, bad, &st);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("joints"), std::string::npos) << st.error_message();
  }

  // Graceful stop, restart: the cache is still there.
  EXPECT_EQ(svc.Stop(SIGTERM), 0);
  ServiceProcess again_svc(ILOT_BIN_DIR "/lut-job", {"--cache", cache});
  ASSERT_TRUE(again_svc.Start()) << again_svc.log();
  auto stub2 = v1::LutJobService::NewStub(testing::Channel(again_svc.address()));
  grpc::ClientContext lctx;
  rpc::SetDeadline(lctx, std::chrono::seconds(30));
  v1::ListLutsResponse list;
  ASSERT_TRUE(stub2->ListLuts(&lctx, {}, &list).ok());
  ASSERT_EQ(list.luts_size(), 1);
  EXPECT_EQ(list.luts(0).content_hash(), done.content_hash());
  grpc::ClientContext gctx;
  rpc::SetDeadline(gctx, std::chrono::seconds(30));
  v1::GetLutRequest gl;
  gl.set_content_hash(done.content_hash());
  v1::LutInfo info;
  ASSERT_TRUE(stub2->GetLut(&gctx, gl, &info).ok());
  EXPECT_EQ(info.runs(), done.lut().runs());
  EXPECT_TRUE(Submit(*stub2, req).cached());
}

TEST(LutJob, CrashMidBuildLeavesNothingThatPassesForComplete) {
  const std::string cache = CacheDir("crash");
  auto req = ScaraRequest(0.0125);  // large enough to still be running when killed
  std::string hash;
  {
    ServiceProcess svc(ILOT_BIN_DIR "/lut-job", {"--cache", cache});
    ASSERT_TRUE(svc.Start()) << svc.log();
    auto stub = v1::LutJobService::NewStub(testing::Channel(svc.address()));
    const auto r = Submit(*stub, req);
    hash = r.content_hash();
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    svc.Stop(SIGKILL);  // workers die with it (PDEATHSIG)
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(fs::exists(cache + "/" + hash + ".lut"));
  ServiceProcess svc(ILOT_BIN_DIR "/lut-job", {"--cache", cache});
  ASSERT_TRUE(svc.Start()) << svc.log();
  // Leftover shards were swept away at start-up.
  EXPECT_TRUE(fs::is_empty(cache + "/jobs"));
  auto stub = v1::LutJobService::NewStub(testing::Channel(svc.address()));
  grpc::ClientContext lctx;
  rpc::SetDeadline(lctx, std::chrono::seconds(30));
  v1::ListLutsResponse list;
  ASSERT_TRUE(stub->ListLuts(&lctx, {}, &list).ok());
  EXPECT_EQ(list.luts_size(), 0);
  // A truncated file planted under the final name is not served as complete.
  req = ScaraRequest();
  const auto r = Submit(*stub, req);
  const auto done = WaitDone(*stub, r.job_id());
  ASSERT_EQ(done.state(), v1::JobProgress::STATE_DONE);
  const std::string path = done.lut().path();
  const std::string bytes = Read(path);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
  auto f = lut::LutFile::Open(path);
  EXPECT_FALSE(f.ok());
  grpc::ClientContext gctx;
  rpc::SetDeadline(gctx, std::chrono::seconds(30));
  v1::GetLutRequest gl;
  gl.set_content_hash(done.content_hash());
  v1::LutInfo info;
  EXPECT_FALSE(stub->GetLut(&gctx, gl, &info).ok());
  // Resubmitting rebuilds it.
  const auto rebuilt = Submit(*stub, req);
  EXPECT_FALSE(rebuilt.cached());
  EXPECT_EQ(WaitDone(*stub, rebuilt.job_id()).state(), v1::JobProgress::STATE_DONE);
  EXPECT_TRUE(lut::LutFile::Open(path).ok());
}

// Requests that cannot be built are INVALID_ARGUMENT naming the field (never a default, never a
// build that cannot finish); CancelJob (ops only) stops a running build, which then fails with
// "cancelled".
TEST(LutJob, RefusesBadRequestsAndCancelsJobs) {
  const std::string cache = CacheDir("refuse");
  ServiceProcess svc(ILOT_BIN_DIR "/lut-job", {"--cache", cache});
  ASSERT_TRUE(svc.Start()) << svc.log();
  auto stub = v1::LutJobService::NewStub(testing::Channel(svc.address()));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Bad {
    std::string want;
    std::function<void(v1::SubmitBuildRequest&)> edit;
  };
  const std::vector<Bad> bad = {
      {"grid.origin_m.x", [&](auto& r) { r.mutable_grid()->mutable_origin_m()->set_x(nan); }},
      {"grid.origin_m.z", [&](auto& r) { r.mutable_grid()->mutable_origin_m()->set_z(inf); }},
      {"grid.cell_m", [&](auto& r) { r.mutable_grid()->set_cell_m(nan); }},
      {"grid.cell_m", [&](auto& r) { r.mutable_grid()->set_cell_m(-0.05); }},
      {"grid.nx", [&](auto& r) { r.mutable_grid()->set_nx(100000); }},
      {"grid.nz", [&](auto& r) { r.mutable_grid()->set_nz(0); }},
      {"bodies: unknown value 99",
       [&](auto& r) { r.set_bodies(static_cast<v1::SubmitBuildRequest::Bodies>(99)); }},
      {"shards", [&](auto& r) { r.set_shards(100000); }},
  };
  for (const Bad& b : bad) {
    v1::SubmitBuildRequest req = ScaraRequest();
    b.edit(req);
    grpc::Status st;
    Submit(*stub, req, &st);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << b.want;
    EXPECT_NE(st.error_message().find(b.want), std::string::npos) << st.error_message();
  }
  // CancelJob: a build that runs for a while, cancelled.
  const auto job = Submit(*stub, ScaraRequest(0.0125));
  ASSERT_FALSE(job.job_id().empty());
  auto cancel = [&](v1::LutJobService::Stub& s, const std::string& id, v1::JobProgress* p) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(30));
    v1::CancelJobRequest req;
    req.set_job_id(id);
    return s.CancelJob(&ctx, req, p);
  };
  v1::JobProgress p;
  auto as_service = v1::LutJobService::NewStub(testing::Channel(svc.address(), "planning"));
  EXPECT_EQ(cancel(*as_service, job.job_id(), &p).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  const grpc::Status st = cancel(*stub, job.job_id(), &p);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(p.job_id(), job.job_id());
  const v1::JobProgress end = WaitDone(*stub, job.job_id());
  EXPECT_EQ(end.state(), v1::JobProgress::STATE_FAILED);
  EXPECT_EQ(end.error(), "cancelled");
  EXPECT_FALSE(fs::exists(cache + "/" + job.content_hash() + ".lut"));
  EXPECT_EQ(cancel(*stub, job.job_id(), &p).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(cancel(*stub, "job-0-0", &p).error_code(), grpc::StatusCode::NOT_FOUND);
  // ilotctl lut cancel speaks the same RPC.
  const auto second = Submit(*stub, ScaraRequest(0.0125));
  ASSERT_FALSE(second.job_id().empty());
  const std::string cmd = std::string(ILOT_BIN_DIR) + "/ilotctl lut cancel --server " +
                          svc.address() + " --tls-dir " + testing::TlsDir() + " --job " +
                          second.job_id() + " > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  EXPECT_EQ(WaitDone(*stub, second.job_id()).error(), "cancelled");
}

}  // namespace
}  // namespace ilot
