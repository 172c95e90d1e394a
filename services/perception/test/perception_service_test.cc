// The perception service's input validation, in-process on a simulated clock: source times are
// bounded by the service's clock (one frame stamped INT64_MAX must not make every later input
// out_of_order or late), a refused input never moves the horizon, and joint values outside the
// robot's limits are refused. Ingest runs over an in-process channel to the service.
#include "perception_service.h"

#include <gtest/gtest.h>

#include <chrono>
#include <limits>

#include "ilot/util/clock.h"

namespace ilot::perceptionsvc {
namespace {

constexpr int64_t kUnix0 = 1'700'000'000'000'000'000;
constexpr int64_t kMs = 1'000'000;
constexpr int64_t kSkew = 2'000 * kMs;
constexpr int64_t kAge = 30'000 * kMs;

double Rejected(prometheus::Registry& registry, const std::string& reason) {
  for (const auto& family : registry.Collect()) {
    if (family.name != "ilot_perception_rejected_frames_total") continue;
    for (const auto& m : family.metric) {
      for (const auto& l : m.label) {
        if (l.name == "reason" && l.value == reason) return m.counter.value;
      }
    }
  }
  return -1;
}

class PerceptionIngest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto sc = scenario::Scenario::Load("scenarios/scara-table.yaml");
    ASSERT_TRUE(sc.ok()) << sc.status();
    scenario_ = *sc;
    auto rig = scenario::PerceptionRig::Create(*sc);
    ASSERT_TRUE(rig.ok()) << rig.status();
    PerceptionOptions options;
    options.max_clock_skew_ns = kSkew;
    options.max_input_age_ns = kAge;
    dut_ = std::make_unique<PerceptionServiceImpl>(*std::move(sc), *std::move(rig), registry_,
                                                   clock_, options);
    grpc::ServerBuilder builder;
    builder.RegisterService(dut_.get());
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    stub_ = v1::PerceptionService::NewStub(server_->InProcessChannel(grpc::ChannelArguments()));
  }
  void TearDown() override {
    if (dut_) dut_->Close();
    if (server_) server_->Shutdown();
  }

  // A well-formed ToF frame (no returns) and joint state, stamped `t`.
  v1::SensorInput Tof(int64_t t) const {
    const scenario::SensorSpec& spec = scenario_.sensors.at(0);
    v1::SensorInput in;
    v1::SensorFrame* f = in.mutable_frame();
    f->set_sensor(spec.name);
    f->mutable_header()->set_source_time_unix_ns(t);
    f->mutable_depth()->set_width(static_cast<uint32_t>(spec.tof.K.width));
    f->mutable_depth()->set_height(static_cast<uint32_t>(spec.tof.K.height));
    f->mutable_depth()->set_depth_m(
        std::string(static_cast<size_t>(spec.tof.K.width * spec.tof.K.height) * 4, '\0'));
    return in;
  }
  v1::SensorInput Joints(int64_t t, std::optional<double> first = {}) const {
    v1::SensorInput in;
    v1::JointState* j = in.mutable_joint_state();
    j->mutable_header()->set_source_time_unix_ns(t);
    for (const robot::Joint& joint : scenario_.robot.joints())
      j->add_positions_rad_or_m(0.5 * (joint.min + joint.max));
    if (first) j->set_positions_rad_or_m(0, *first);
    return in;
  }

  v1::IngestSummary Ingest(const std::vector<v1::SensorInput>& inputs) {
    grpc::ClientContext ctx;
    v1::IngestSummary summary;
    auto writer = stub_->Ingest(&ctx, &summary);
    for (const auto& in : inputs) EXPECT_TRUE(writer->Write(in));
    writer->WritesDone();
    const grpc::Status st = writer->Finish();
    EXPECT_TRUE(st.ok()) << st.error_message();
    return summary;
  }

  v1::PerceptionStats Stats() {
    v1::PerceptionStats s;
    EXPECT_TRUE(dut_->GetStats(nullptr, nullptr, &s).ok());
    return s;
  }

  util::SimulatedClock clock_{0, kUnix0};
  scenario::Scenario scenario_;
  prometheus::Registry registry_;
  std::unique_ptr<PerceptionServiceImpl> dut_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::PerceptionService::Stub> stub_;
};

TEST_F(PerceptionIngest, AFrameStampedInTheFarFutureIsRefusedAndLaterInputsAreAccepted) {
  constexpr int64_t kMax = std::numeric_limits<int64_t>::max();
  const int64_t now = kUnix0;
  const v1::IngestSummary s = Ingest({
      Joints(now + 1 * kMs),
      Tof(kMax),             // poisoned: would move the horizon past everything
      Joints(kMax),          // the same for the joint state stream
      Tof(now + kSkew + 1),  // just outside the window
      Tof(now - kAge - 1),   // stale: just outside the window behind
      Tof(now + 2 * kMs),    // normal inputs from here on
      Joints(now + 3 * kMs), Tof(now + 40 * kMs),
      Joints(now + kSkew),  // at the edge of the window: accepted
  });
  EXPECT_EQ(s.accepted_frames(), 2u);
  EXPECT_EQ(s.accepted_joint_states(), 3u);
  EXPECT_EQ(s.rejected(), 4u);
  ASSERT_EQ(s.rejected_by_reason().size(), 1u);
  EXPECT_EQ(s.rejected_by_reason().at("clock_skew"), 4u);
  const v1::PerceptionStats stats = Stats();
  EXPECT_EQ(stats.horizon_unix_ns(), now + kSkew);  // the last accepted input's time
  EXPECT_EQ(stats.sensors(0).last_source_time_unix_ns(), now + 40 * kMs);
  EXPECT_EQ(Rejected(registry_, "clock_skew"), 4.0);
  EXPECT_EQ(Rejected(registry_, "out_of_order"), 0.0);
  EXPECT_EQ(Rejected(registry_, "late"), 0.0);

  // The window moves with the clock: 10 s later, inputs stamped then are accepted, and the
  // poisoned stamp is still refused; so is one late by more than the age bound.
  clock_.AdvanceNs(10'000 * kMs);
  const int64_t later = kUnix0 + 10'000 * kMs;
  const v1::IngestSummary s2 =
      Ingest({Tof(kMax), Tof(later - 5'000 * kMs), Joints(later + kMs), Tof(later - kAge - kMs)});
  EXPECT_EQ(s2.accepted_frames(), 1u);  // 5 s behind the clock: within the age bound
  EXPECT_EQ(s2.accepted_joint_states(), 1u);
  EXPECT_EQ(s2.rejected_by_reason().at("clock_skew"), 2u);
  EXPECT_EQ(Stats().horizon_unix_ns(), later + kMs);
}

// A joint value of 1e300 (or anything well outside the joint's limits) is refused, counted as
// out_of_range, and moves no horizon; one within the limits' margin is taken.
TEST_F(PerceptionIngest, JointValuesOutsideTheLimitsAreRefused) {
  const robot::Joint& j0 = scenario_.robot.joints().at(0);
  const double range = j0.max - j0.min;
  const v1::IngestSummary s = Ingest({
      Joints(kUnix0 + 1 * kMs, 1e300), Joints(kUnix0 + 2 * kMs, -1e300),
      Joints(kUnix0 + 3 * kMs, j0.max + 0.2 * range),
      Joints(kUnix0 + 4 * kMs, j0.max + 0.01 * range),  // encoder overshoot: accepted
  });
  EXPECT_EQ(s.accepted_joint_states(), 1u);
  EXPECT_EQ(s.rejected_by_reason().at("out_of_range"), 3u);
  EXPECT_EQ(Stats().horizon_unix_ns(), kUnix0 + 4 * kMs);
  EXPECT_EQ(Rejected(registry_, "out_of_range"), 3.0);
}

// The frames of one instant are fused as soon as every sensor has sent its frame.
TEST(BundleComplete, WhenEverySensorHasSentThisInstantsFrame) {
  const int64_t t = 10 * 66'666'666;
  EXPECT_TRUE(BundleComplete(t, std::vector<int64_t>{t, t, t}));
  EXPECT_FALSE(BundleComplete(t, std::vector<int64_t>{t, t, t - 66'666'666}));
  EXPECT_FALSE(BundleComplete(t, std::vector<int64_t>{t, 0, t}));  // never seen yet
}

// Through Ingest: scara-table's one camera, so each frame is fused when it arrives; the frame's
// update is published (people stream) before the next input is written.
TEST_F(PerceptionIngest, AnInstantIsFusedWhenItsLastFrameArrives) {
  grpc::ClientContext people_ctx;  // a deadline: without the fused-on-arrival rule Read waits
  people_ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::SubscribeRequest req;
  auto people = stub_->People(&people_ctx, req);
  v1::PeopleUpdate first;
  ASSERT_TRUE(people->Read(&first));  // the current people
  grpc::ClientContext ctx;
  v1::IngestSummary summary;
  auto writer = stub_->Ingest(&ctx, &summary);
  ASSERT_TRUE(writer->Write(Tof(kUnix0 + 1 * kMs)));
  v1::PeopleUpdate after;
  ASSERT_TRUE(people->Read(&after));  // no later input was written: fused on arrival
  EXPECT_EQ(after.header().source_time_unix_ns(), kUnix0 + 1 * kMs);
  writer->WritesDone();
  EXPECT_TRUE(writer->Finish().ok());
  EXPECT_EQ(summary.grid_updates(), 1u);
  people_ctx.TryCancel();
  v1::PeopleUpdate rest;
  while (people->Read(&rest)) {
  }
}

// A still cell changes no cell, yet every fused instant sends a delta (empty then): it says the
// grid is current to its source time, so cspace projects and publishes it and the safety
// monitor's C-space input stays fresh (it went stale and stopped a still robot).
TEST_F(PerceptionIngest, EveryFusedInstantSendsADeltaEvenWithoutChanges) {
  grpc::ClientContext grid_ctx;
  grid_ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto grid = stub_->GridUpdates(&grid_ctx, v1::SubscribeRequest());
  v1::GridDelta snapshot;
  ASSERT_TRUE(grid->Read(&snapshot));
  ASSERT_TRUE(snapshot.snapshot());
  const v1::IngestSummary s = Ingest({Tof(kUnix0 + 1 * kMs), Tof(kUnix0 + 2 * kMs)});
  EXPECT_EQ(s.grid_updates(), 2u);
  std::vector<int64_t> sources;
  v1::GridDelta d;
  while (sources.size() < 2 && grid->Read(&d)) {
    if (!d.snapshot()) sources.push_back(d.header().source_time_unix_ns());
  }
  EXPECT_EQ(sources, (std::vector<int64_t>{kUnix0 + 1 * kMs, kUnix0 + 2 * kMs}));
  EXPECT_EQ(d.cells_size(), 0);  // the second frame, the same as the first: nothing changed
  grid_ctx.TryCancel();
  while (grid->Read(&d)) {
  }
}

}  // namespace
}  // namespace ilot::perceptionsvc
