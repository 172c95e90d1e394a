// The request size limits of services/rpc/limits.h: each is sized to the largest real request of
// its service, measured here from the shipped scenarios and robots (a change there that makes a
// bigger message fails this test), and a message just over a limit is refused by a real server
// with RESOURCE_EXHAUSTED while the largest real one passes.
#include "ilot/rpc/limits.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "ilot/rpc/client.h"
#include "ilot/rpc/server.h"
#include "ilot/scenario/scenario.h"
#include "ilot/v1/controller.pb.h"
#include "ilot/v1/lut.pb.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "ilot/v1/perception.grpc.pb.h"
#include "ilot/v1/planning.pb.h"

namespace ilot::rpc {
namespace {

namespace fs = std::filesystem;

std::vector<scenario::Scenario> ShippedScenarios() {
  std::vector<scenario::Scenario> out;
  for (const auto& e : fs::directory_iterator("scenarios")) {
    if (e.path().extension() != ".yaml") continue;
    auto s = scenario::Scenario::Load(e.path().string());
    EXPECT_TRUE(s.ok()) << e.path() << ": " << s.status();
    if (s.ok()) out.push_back(*std::move(s));
  }
  EXPECT_GE(out.size(), 3u);
  return out;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A frame of `sensor` as ilot-sim sends it (the payload's size is what matters).
v1::SensorInput FrameOf(const scenario::SensorSpec& sensor) {
  v1::SensorInput in;
  v1::SensorFrame* f = in.mutable_frame();
  f->mutable_header()->set_source_time_unix_ns(1'700'000'000'000'000'000);
  f->mutable_header()->set_publish_time_unix_ns(1'700'000'000'000'000'000);
  f->mutable_header()->set_sequence(1'000'000'000);
  f->set_sensor(sensor.name);
  switch (sensor.kind) {
    case sensors::SensorKind::kTof: {
      const auto& K = sensor.tof.K;
      f->mutable_depth()->set_width(K.width);
      f->mutable_depth()->set_height(K.height);
      f->mutable_depth()->set_depth_m(std::string(std::size_t(K.width) * K.height * 4, 'd'));
      break;
    }
    case sensors::SensorKind::kRgb: {
      const auto& K = sensor.rgb.K;
      f->mutable_rgb()->set_width(K.width);
      f->mutable_rgb()->set_height(K.height);
      f->mutable_rgb()->set_bgr8(std::string(std::size_t(K.width) * K.height * 3, 'c'));
      break;
    }
    case sensors::SensorKind::kLidar:
      for (int i = 0; i < sensor.lidar.num_beams(); ++i) f->mutable_scan()->add_ranges_m(7.5f);
      break;
  }
  return in;
}

// The largest real request of each service.
struct Largest {
  v1::SensorInput frame;   // perception Ingest
  v1::GridDelta snapshot;  // cspace Project
  v1::SubmitMissionRequest mission;
  v1::JointTrajectory trajectory;  // ilot-sim SetTrajectory
  v1::SubmitBuildRequest build;    // lut-job
  v1::SetGoalRequest goal;         // planning
};

Largest MeasureLargest() {
  Largest l;
  std::size_t max_joints = 0;
  for (const scenario::Scenario& sc : ShippedScenarios()) {
    max_joints = std::max(max_joints, sc.robot.joints().size());
    for (const auto& s : sc.sensors) {
      v1::SensorInput f = FrameOf(s);
      if (f.ByteSizeLong() > l.frame.ByteSizeLong()) l.frame = f;
    }
    // Every cell listed (a snapshot of a full cell; real ones list the occupied cells only).
    const auto& g = sc.grid;
    if (g.Cells() > static_cast<int64_t>(l.snapshot.cells_size())) {
      v1::GridDelta d;
      d.mutable_header()->set_sequence(1'000'000'000);
      d.mutable_header()->set_source_time_unix_ns(1'700'000'000'000'000'000);
      d.mutable_grid()->set_nx(static_cast<uint32_t>(g.dims[0]));
      d.mutable_grid()->set_ny(static_cast<uint32_t>(g.dims[1]));
      d.mutable_grid()->set_nz(static_cast<uint32_t>(g.dims[2]));
      d.mutable_grid()->mutable_origin_m()->set_x(g.origin_0.x());
      d.mutable_grid()->mutable_origin_m()->set_y(g.origin_0.y());
      d.mutable_grid()->mutable_origin_m()->set_z(g.origin_0.z());
      d.mutable_grid()->set_cell_m(g.cell_m);
      for (int64_t c = 0; c < g.Cells(); ++c) d.add_cells(static_cast<uint32_t>(c));
      d.set_labels(std::string(static_cast<std::size_t>(g.Cells()), '\x03'));
      d.set_snapshot(true);
      l.snapshot = std::move(d);
    }
  }
  EXPECT_GE(max_joints, 6u);
  for (int t = 0; t < 100; ++t) {  // kMaxTasks
    auto* task = l.mission.add_tasks();
    for (v1::Target* target : {task->mutable_pick(), task->mutable_place()}) {
      for (std::size_t j = 0; j < max_joints; ++j) target->mutable_joints()->add_values(-1.2345678);
    }
  }
  l.mission.set_priority(100);
  l.mission.set_deadline_unix_ns(1'800'000'000'000'000'000);
  l.mission.set_idempotency_key(std::string(128, 'k'));
  l.mission.set_description(std::string(256, 'd'));
  for (int w = 0; w < limits::kMaxTrajectoryWaypoints; ++w) {
    auto* p = l.trajectory.add_waypoints();
    for (std::size_t j = 0; j < max_joints; ++j) {
      p->add_q(-1.2345678);
      p->add_qdot(0.5);
    }
    p->set_t_s(w * 0.01);
  }
  for (const auto& e : fs::directory_iterator("robots")) {
    if (e.path().extension() != ".yaml") continue;
    std::string text = ReadFile(e.path());
    if (text.size() > l.build.robot_yaml().size()) l.build.set_robot_yaml(text);
  }
  for (const auto& e : fs::directory_iterator("robots/tools")) {
    l.build.add_part_yaml(ReadFile(e.path()));
  }
  for (std::size_t j = 0; j < max_joints; ++j) l.goal.mutable_joints()->add_values(1.0);
  return l;
}

TEST(RequestLimits, EachIsSizedToTheLargestRealRequestOfItsService) {
  const Largest l = MeasureLargest();
  // The 640x480 ToF of baxter-table is the largest frame.
  EXPECT_GE(l.frame.ByteSizeLong(), 640u * 480u * 4u);
  const std::pair<const char*, std::size_t> measured[] = {
      {"perception", l.frame.ByteSizeLong()},
      {"cspace", l.snapshot.ByteSizeLong()},
      {"mission", l.mission.ByteSizeLong()},
      {"ilot-sim", l.trajectory.ByteSizeLong()},
      {"lut-job", l.build.ByteSizeLong()},
      {"planning", l.goal.ByteSizeLong()},
      {"safety-monitor", v1::SubmitBuildRequest().ByteSizeLong()},
  };
  for (const auto& [service, bytes] : measured) {
    std::printf("{\"service\": \"%s\", \"largest_request_bytes\": %zu, \"limit_bytes\": %d}\n",
                service, bytes, limits::MaxRequestBytes(service));
    EXPECT_EQ(limits::MaxRequestBytes(service), limits::SizedTo(static_cast<long long>(bytes)))
        << service << ": largest real request " << bytes << " bytes";
    EXPECT_GE(limits::MaxRequestBytes(service), bytes * limits::kMargin) << service;
  }
  EXPECT_EQ(limits::kRequestLimits.size(), std::size(measured));
  for (const auto& s : ports::kAll) {
    EXPECT_NE(limits::MaxRequestBytes(s.name), limits::kDefaultBytes - 1) << s.name;
    bool listed = false;
    for (const auto& l2 : limits::kRequestLimits) listed |= l2.service == s.name;
    EXPECT_TRUE(listed) << s.name << " has no entry in limits::kRequestLimits";
  }
}

TEST(RequestLimits, SizedToRoundsUpToAPowerOfTwoWithTheMargin) {
  EXPECT_EQ(limits::SizedTo(0), limits::kFloorBytes);
  EXPECT_EQ(limits::SizedTo(1'228'900), 2 * limits::kMiB);
  EXPECT_EQ(limits::SizedTo(1'500'000), 4 * limits::kMiB);  // 2.25 MB > 2 MiB
}

class Frames final : public v1::PerceptionService::Service {
 public:
  grpc::Status Ingest(grpc::ServerContext*, grpc::ServerReader<v1::SensorInput>* reader,
                      v1::IngestSummary* resp) override {
    v1::SensorInput in;
    while (reader->Read(&in)) resp->set_accepted_frames(resp->accepted_frames() + 1);
    return grpc::Status::OK;
  }
};

class Missions final : public v1::MissionService::Service {
 public:
  grpc::Status Submit(grpc::ServerContext*, const v1::SubmitMissionRequest* req,
                      v1::SubmitMissionResponse* resp) override {
    resp->mutable_mission()->set_id(static_cast<uint64_t>(req->tasks_size()));
    return grpc::Status::OK;
  }
};

class RequestLimitServer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir() + "/ilot_limits_test_certs";
    const std::string cmd = "bash scripts/dev_certs.sh " + dir_ + " >/dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
  }
  std::unique_ptr<Server> Start(const ServicePorts& ports, grpc::Service* service,
                                cli::Args extra = {}) {
    cli::Args args = {"--listen", "127.0.0.1:0", "--metrics-listen", "", "--tls-dir", dir_};
    args.insert(args.end(), extra.begin(), extra.end());
    auto o = ServerOptions::FromArgs(ports, args);
    EXPECT_TRUE(o.status.ok()) << o.status;
    auto s = Server::Start(o, {service});
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? *std::move(s) : nullptr;
  }
  static std::shared_ptr<grpc::Channel> Client(const std::string& address) {
    auto sec = Security::FromArgs({"--tls-dir", dir_}, "ops");
    EXPECT_TRUE(sec.ok()) << sec.status();
    auto c = Credentials::Load(*sec);
    EXPECT_TRUE(c.ok()) << c.status();
    return MakeChannel(address, **c);
  }
  static grpc::Status Send(v1::PerceptionService::Stub& stub, const v1::SensorInput& in,
                           v1::IngestSummary* out) {
    grpc::ClientContext ctx;
    SetDeadline(ctx, std::chrono::seconds(20));
    auto w = stub.Ingest(&ctx, out);
    w->Write(in);
    w->WritesDone();
    return w->Finish();
  }
  static inline std::string dir_;
};

TEST_F(RequestLimitServer, PerceptionTakesTheLargestFrameAndRefusesOneByteMore) {
  Frames impl;
  auto server = Start(ports::kPerception, &impl);
  ASSERT_NE(server, nullptr);
  auto stub = v1::PerceptionService::NewStub(Client(server->address()));
  v1::SensorInput frame = MeasureLargest().frame;
  v1::IngestSummary sum;
  grpc::Status st = Send(*stub, frame, &sum);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(sum.accepted_frames(), 1u);

  const int limit = limits::MaxRequestBytes("perception");
  auto* depth = frame.mutable_frame()->mutable_depth()->mutable_depth_m();
  depth->append(static_cast<std::size_t>(limit) - frame.ByteSizeLong() + 1, 'x');
  ASSERT_EQ(frame.ByteSizeLong(), static_cast<std::size_t>(limit) + 1);
  st = Send(*stub, frame, &sum);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  // Exactly at the limit still passes.
  depth->pop_back();
  st = Send(*stub, frame, &sum);
  EXPECT_TRUE(st.ok()) << st.error_message();
}

TEST_F(RequestLimitServer, MissionTakesTheLargestSubmitAndRefusesOneByteMore) {
  Missions impl;
  auto server = Start(ports::kMission, &impl);
  ASSERT_NE(server, nullptr);
  auto stub = v1::MissionService::NewStub(Client(server->address()));
  v1::SubmitMissionRequest req = MeasureLargest().mission;
  auto submit = [&] {
    grpc::ClientContext ctx;
    SetDeadline(ctx, std::chrono::seconds(10));
    v1::SubmitMissionResponse resp;
    return stub->Submit(&ctx, req, &resp);
  };
  grpc::Status st = submit();
  ASSERT_TRUE(st.ok()) << st.error_message();
  const int limit = limits::MaxRequestBytes("mission");
  req.mutable_description()->append(static_cast<std::size_t>(limit) - req.ByteSizeLong() + 1, 'x');
  // (+1 byte may lengthen the description's varint length; the request is over either way.)
  ASSERT_GT(req.ByteSizeLong(), static_cast<std::size_t>(limit));
  ASSERT_LE(req.ByteSizeLong(), static_cast<std::size_t>(limit) + 3);
  st = submit();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
}

TEST_F(RequestLimitServer, TheFlagOverridesTheTableAndIsChecked) {
  auto o = ServerOptions::FromArgs(ports::kMission, {"--insecure", "--max-receive-bytes", "abc"});
  EXPECT_FALSE(o.status.ok());
  EXPECT_NE(o.status.message().find("--max-receive-bytes"), std::string::npos) << o.status;
  o = ServerOptions::FromArgs(ports::kMission, {"--insecure", "--max-receive-bytes", "12"});
  EXPECT_FALSE(o.status.ok());  // below 1 KiB
  o = ServerOptions::FromArgs(ports::kMission, {"--insecure", "--max-receive-bytes", "2097152"});
  EXPECT_TRUE(o.status.ok()) << o.status;
  EXPECT_EQ(o.max_receive_message_bytes, 2 * limits::kMiB);
  o = ServerOptions::FromArgs(ports::kPerception, {"--insecure"});
  EXPECT_EQ(o.max_receive_message_bytes, limits::MaxRequestBytes("perception"));
}

}  // namespace
}  // namespace ilot::rpc
