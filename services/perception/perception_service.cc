#include "perception_service.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "ilot/rpc/grid_convert.h"
#include "ilot/rpc/server.h"

namespace ilot::perceptionsvc {
namespace {

constexpr perception::CellLabel kLabels[] = {
    perception::CellLabel::kUnknown, perception::CellLabel::kFree,
    perception::CellLabel::kRobot,   perception::CellLabel::kBackground,
    perception::CellLabel::kHuman,   perception::CellLabel::kObstacle};

v1::WorkspaceGrid GridProto(const grid::WorkspaceGrid& g) {
  v1::WorkspaceGrid p;
  rpc::ToProto(g, &p);
  return p;
}

prometheus::Histogram::BucketBoundaries AgeBuckets() {
  return {0.001, 0.002, 0.005, 0.01, 0.015, 0.02, 0.025, 0.033,
          0.05,  0.075, 0.1,   0.15, 0.2,   0.5,  1.0};
}

double AgeS(std::int64_t later_ns, std::int64_t source_ns) {
  return static_cast<double>(later_ns - source_ns) * 1e-9;
}

}  // namespace

PerceptionServiceImpl::PerceptionServiceImpl(scenario::Scenario scenario,
                                             std::unique_ptr<scenario::PerceptionRig> rig,
                                             prometheus::Registry& registry,
                                             const util::Clock& clock, PerceptionOptions options)
    : clock_(clock),
      options_(options),
      scenario_(std::move(scenario)),
      rig_(std::move(rig)),
      grid_proto_(GridProto(rig_->grid().spec())),
      sensor_last_ns_(scenario_.sensors.size(), 0),
      sensor_accepted_(scenario_.sensors.size(), 0),
      rejected_family_(prometheus::BuildCounter()
                           .Name("ilot_perception_rejected_frames_total")
                           .Help("Sensor frames and joint states refused, by reason")
                           .Register(registry)),
      accepted_family_(prometheus::BuildCounter()
                           .Name("ilot_perception_accepted_inputs_total")
                           .Help("Sensor frames and joint states accepted, by kind")
                           .Register(registry)),
      resyncs_(prometheus::BuildCounter()
                   .Name("ilot_perception_subscriber_resyncs_total")
                   .Help("Grid subscribers that fell behind and were sent a snapshot instead")
                   .Register(registry)
                   .Add({})),
      fuse_ms_(
          prometheus::BuildHistogram()
              .Name("ilot_perception_fuse_ms")
              .Help("Time to fuse one bundle of frames into the grid (ms)")
              .Register(registry)
              .Add({}, prometheus::Histogram::BucketBoundaries{1, 2, 5, 10, 20, 50, 100, 200})),
      age_family_(prometheus::BuildHistogram()
                      .Name("ilot_perception_input_age_seconds")
                      .Help("Age of a sensor frame's source time (s) when its sensor sent it "
                            "(stage=sent, the frame header's publish time), when perception "
                            "received it (received), and when the grid delta fused from it was "
                            "published (published)")
                      .Register(registry)),
      age_sent_s_(age_family_.Add({{"stage", "sent"}}, AgeBuckets())),
      age_received_s_(age_family_.Add({{"stage", "received"}}, AgeBuckets())),
      age_published_s_(age_family_.Add({{"stage", "published"}}, AgeBuckets())) {
  // Make every reason visible at 0 from the start, so dashboards and alerts see the series.
  for (const char* r :
       {"unknown_sensor", "wrong_kind", "wrong_size", "non_finite", "out_of_range", "no_timestamp",
        "empty", "clock_skew", "out_of_order", "late", "fuse_failed"}) {
    rejected_family_.Add({{"reason", r}});
  }
}

void PerceptionServiceImpl::Reject(const Rejection& r, v1::IngestSummary* summary) {
  rejected_family_.Add({{"reason", r.reason}}).Increment();
  ++rejected_;
  const std::uint64_t n = ++rejected_by_reason_[r.reason];
  if (summary != nullptr) {
    summary->set_rejected(summary->rejected() + 1);
    ++(*summary->mutable_rejected_by_reason())[r.reason];
  }
  if (n <= 20 || n % 1000 == 0) {  // a broken driver must not flood the log
    rpc::Log("perception", "WARN",
             absl::StrCat("rejected (", r.reason, ", #", n, "): ", r.message));
  }
}

std::optional<Rejection> PerceptionServiceImpl::CheckSkew(std::int64_t stamp_ns,
                                                          const std::string& what) const {
  const std::int64_t now = clock_.UnixNs();
  // In int64 without overflow: stamp_ns > 0 (validated) and now > 0.
  const std::int64_t ahead = stamp_ns >= now ? stamp_ns - now : 0;
  const std::int64_t behind = stamp_ns < now ? now - stamp_ns : 0;
  if (ahead <= options_.max_clock_skew_ns && behind <= options_.max_input_age_ns) {
    return std::nullopt;
  }
  if (ahead > 0) {
    return Rejection{"clock_skew",
                     absl::StrCat(what, ": source time ", stamp_ns, " is ", ahead,
                                  " ns ahead of this clock (", now, "); at most ",
                                  options_.max_clock_skew_ns, " ns allowed (--max-clock-skew-s)")};
  }
  return Rejection{
      "clock_skew",
      absl::StrCat(what, ": source time ", stamp_ns, " is ", behind, " ns behind this clock (", now,
                   "); at most ", options_.max_input_age_ns, " ns allowed (--max-input-age-s)")};
}

void PerceptionServiceImpl::Accept(const v1::SensorInput& in, v1::IngestSummary* summary) {
  if (in.has_frame()) {
    Checked<sensors::SensorFrame> c = FrameFromProto(in.frame(), scenario_);
    if (const Rejection* r = std::get_if<Rejection>(&c)) return Reject(*r, summary);
    sensors::SensorFrame& f = std::get<sensors::SensorFrame>(c);
    const auto i = static_cast<std::size_t>(f.sensor);
    const std::string& name = scenario_.sensors[i].name;
    if (auto r = CheckSkew(f.stamp_ns, absl::StrCat("sensor '", name, "'"))) {
      return Reject(*r, summary);
    }
    if (f.stamp_ns <= sensor_last_ns_[i]) {
      return Reject(
          {"out_of_order", absl::StrCat("sensor '", name, "': source time ", f.stamp_ns,
                                        " is not after its previous frame's ", sensor_last_ns_[i])},
          summary);
    }
    if (f.stamp_ns < horizon_ns_) {
      return Reject(
          {"late", absl::StrCat("sensor '", name, "': source time ", f.stamp_ns, " is ",
                                horizon_ns_ - f.stamp_ns, " ns behind inputs already accepted")},
          summary);
    }
    FlushBefore(f.stamp_ns, summary);
    sensor_last_ns_[i] = f.stamp_ns;
    horizon_ns_ = f.stamp_ns;
    ++sensor_accepted_[i];
    ++accepted_frames_;
    if (const std::int64_t sent = in.frame().header().publish_time_unix_ns(); sent > 0) {
      age_sent_s_.Observe(AgeS(sent, f.stamp_ns));
    }
    age_received_s_.Observe(AgeS(clock_.UnixNs(), f.stamp_ns));
    summary->set_accepted_frames(summary->accepted_frames() + 1);
    accepted_family_.Add({{"kind", sensors::ToString(f.kind)}}).Increment();
    pending_->frames.push_back(std::move(f));
    // Every frame of this instant is in: fuse now rather than when the next input arrives.
    if (BundleComplete(pending_->stamp_ns, sensor_last_ns_)) Flush(summary);
  } else if (in.has_joint_state()) {
    Checked<sensors::JointState> c = JointStateFromProto(in.joint_state(), scenario_);
    if (const Rejection* r = std::get_if<Rejection>(&c)) return Reject(*r, summary);
    sensors::JointState& js = std::get<sensors::JointState>(c);
    if (auto r = CheckSkew(js.stamp_ns, "joint state")) return Reject(*r, summary);
    if (js.stamp_ns <= joints_last_ns_) {
      return Reject(
          {"out_of_order", absl::StrCat("joint state: source time ", js.stamp_ns,
                                        " is not after the previous one's ", joints_last_ns_)},
          summary);
    }
    if (js.stamp_ns < horizon_ns_) {
      return Reject(
          {"late", absl::StrCat("joint state: source time ", js.stamp_ns, " is ",
                                horizon_ns_ - js.stamp_ns, " ns behind inputs already accepted")},
          summary);
    }
    FlushBefore(js.stamp_ns, summary);
    joints_last_ns_ = js.stamp_ns;
    horizon_ns_ = js.stamp_ns;
    ++accepted_joints_;
    summary->set_accepted_joint_states(summary->accepted_joint_states() + 1);
    accepted_family_.Add({{"kind", "joint_state"}}).Increment();
    pending_->joints = std::move(js);
  } else {
    Reject({"empty", "input with neither a frame nor a joint state"}, summary);
  }
}

bool BundleComplete(std::int64_t stamp_ns, std::span<const std::int64_t> last_ns) {
  return std::all_of(last_ns.begin(), last_ns.end(), [&](std::int64_t t) { return t == stamp_ns; });
}

void PerceptionServiceImpl::FlushBefore(std::int64_t stamp_ns, v1::IngestSummary* summary) {
  if (pending_ && pending_->stamp_ns < stamp_ns) Flush(summary);
  if (!pending_) {
    pending_.emplace();
    pending_->stamp_ns = stamp_ns;
  }
}

void PerceptionServiceImpl::Flush(v1::IngestSummary* summary) {
  if (!pending_) return;
  const sensors::SensorBundle bundle = std::move(*pending_);
  pending_.reset();
  const std::int64_t t0 = clock_.MonotonicNs();
  absl::StatusOr<std::optional<perception::GridUpdate>> up = rig_->Feed(bundle);
  if (!up.ok()) {  // the rig leaves the grid untouched on error
    Reject({"fuse_failed", absl::StrCat("bundle at ", bundle.stamp_ns, " (", bundle.frames.size(),
                                        " frames): ", up.status().message())},
           summary);
    return;
  }
  if (!up->has_value()) return;  // a joint state only, or only RGB
  fuse_ms_.Observe(clock_.MsSince(t0));
  fused_ns_ = bundle.stamp_ns;
  Publish(**up);
  if (summary != nullptr) summary->set_grid_updates(summary->grid_updates() + 1);
}

void PerceptionServiceImpl::Publish(const perception::GridUpdate& up) {
  // The update's delta first, then its people. A delta goes out for every fused instant, empty
  // when no cell changed: it says the grid is current to its source time, so cspace publishes
  // an update for it too and the safety monitor's C-space input stays fresh in a still cell.
  {
    auto d = std::make_shared<v1::GridDelta>();
    d->mutable_header()->set_sequence(++seq_);
    d->mutable_header()->set_source_time_unix_ns(up.stamp_ns);
    d->mutable_header()->set_publish_time_unix_ns(clock_.UnixNs());
    age_published_s_.Observe(AgeS(d->header().publish_time_unix_ns(), up.stamp_ns));
    *d->mutable_grid() = grid_proto_;
    d->mutable_cells()->Reserve(static_cast<int>(up.changes.size()));
    std::string labels(up.changes.size(), '\0');
    for (std::size_t i = 0; i < up.changes.size(); ++i) {
      d->add_cells(up.changes[i].cell);
      labels[i] = static_cast<char>(ToProto(up.changes[i].label));
    }
    d->set_labels(std::move(labels));
    for (GridSubscriber* s : grid_subs_) {
      if (s->snapshot_due) continue;  // the snapshot will include this delta
      if (s->queue.size() >= kMaxQueuedDeltas) {
        s->queue.clear();
        s->snapshot_due = true;
        resyncs_.Increment();
        continue;
      }
      s->queue.push_back(d);
    }
  }
  ++people_seq_;
  people_.Publish(PeopleNow());
  cv_.notify_all();
}

v1::GridDelta PerceptionServiceImpl::Snapshot() const {
  v1::GridDelta d;
  d.mutable_header()->set_sequence(seq_);
  d.mutable_header()->set_source_time_unix_ns(fused_ns_);
  d.mutable_header()->set_publish_time_unix_ns(clock_.UnixNs());
  *d.mutable_grid() = grid_proto_;
  d.set_snapshot(true);
  const perception::SemanticGrid& g = rig_->grid();
  std::string labels;
  for (std::uint32_t c = 0; c < g.spec().Cells(); ++c) {
    const perception::CellLabel l = g.label(c);
    if (l == perception::CellLabel::kFree) continue;
    d.add_cells(c);
    labels.push_back(static_cast<char>(ToProto(l)));
  }
  d.set_labels(std::move(labels));
  return d;
}

v1::PeopleUpdate PerceptionServiceImpl::PeopleNow() const {
  v1::PeopleUpdate u;
  u.mutable_header()->set_sequence(people_seq_);
  u.mutable_header()->set_source_time_unix_ns(fused_ns_);
  u.mutable_header()->set_publish_time_unix_ns(clock_.UnixNs());
  for (const perception::TrackedPerson& p : rig_->grid().people())
    *u.add_people() = ToProto(p, rig_->X_W0());
  return u;
}

grpc::Status PerceptionServiceImpl::Ingest(grpc::ServerContext* ctx,
                                           grpc::ServerReader<v1::SensorInput>* reader,
                                           v1::IngestSummary* summary) {
  v1::SensorInput in;
  while (!ctx->IsCancelled() && reader->Read(&in)) {
    std::lock_guard<std::mutex> lock(mu_);
    Accept(in, summary);
  }
  std::lock_guard<std::mutex> lock(mu_);
  Flush(summary);  // the stream's last instant
  if (ctx->IsCancelled()) return {grpc::StatusCode::CANCELLED, "ingest cancelled"};
  return grpc::Status::OK;
}

grpc::Status PerceptionServiceImpl::GridUpdates(grpc::ServerContext* ctx,
                                                const v1::SubscribeRequest*,
                                                grpc::ServerWriter<v1::GridDelta>* writer) {
  GridSubscriber me;
  {
    std::lock_guard<std::mutex> lock(mu_);
    grid_subs_.push_back(&me);
  }
  while (true) {
    std::shared_ptr<const v1::GridDelta> msg;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(200),
                   [&] { return me.snapshot_due || !me.queue.empty() || closed_; });
      if (closed_ || ctx->IsCancelled()) break;
      if (me.snapshot_due) {
        msg = std::make_shared<v1::GridDelta>(Snapshot());
        me.snapshot_due = false;
      } else if (!me.queue.empty()) {
        msg = std::move(me.queue.front());
        me.queue.pop_front();
      } else {
        continue;
      }
    }
    if (!writer->Write(*msg)) break;
  }
  std::lock_guard<std::mutex> lock(mu_);
  grid_subs_.remove(&me);
  return grpc::Status::OK;
}

grpc::Status PerceptionServiceImpl::People(grpc::ServerContext* ctx, const v1::SubscribeRequest*,
                                           grpc::ServerWriter<v1::PeopleUpdate>* writer) {
  std::unique_ptr<rpc::LatestStream<v1::PeopleUpdate>::Subscription> sub;
  {
    std::lock_guard<std::mutex> lock(mu_);
    sub = people_.Subscribe(PeopleNow());
  }
  return people_.Serve(ctx, writer, std::move(sub));
}

grpc::Status PerceptionServiceImpl::GetStats(grpc::ServerContext*, const v1::GetStatsRequest*,
                                             v1::PerceptionStats* resp) {
  std::lock_guard<std::mutex> lock(mu_);
  resp->set_scenario(scenario_.name);
  *resp->mutable_grid() = grid_proto_;
  resp->set_accepted_frames(accepted_frames_);
  resp->set_accepted_joint_states(accepted_joints_);
  resp->set_rejected(rejected_);
  for (const auto& [reason, n] : rejected_by_reason_)
    (*resp->mutable_rejected_by_reason())[reason] = n;
  resp->set_grid_updates(seq_);
  resp->set_horizon_unix_ns(horizon_ns_);
  for (std::size_t i = 0; i < scenario_.sensors.size(); ++i) {
    v1::SensorStats* s = resp->add_sensors();
    s->set_name(scenario_.sensors[i].name);
    s->set_kind(sensors::ToString(scenario_.sensors[i].kind));
    s->set_accepted(sensor_accepted_[i]);
    s->set_last_source_time_unix_ns(sensor_last_ns_[i]);
  }
  for (perception::CellLabel l : kLabels) {
    (*resp->mutable_cells_by_label())[LabelName(l)] = rig_->grid().Count(l);
  }
  resp->set_people(static_cast<std::uint32_t>(rig_->grid().people().size()));
  return grpc::Status::OK;
}

void PerceptionServiceImpl::FollowSensors(std::shared_ptr<grpc::Channel> channel,
                                          const std::string& address) {
  std::shared_ptr<v1::SimService::Stub> stub = v1::SimService::NewStub(std::move(channel));
  follower_ = std::make_unique<rpc::StreamFollower<v1::SensorInput>>(
      "perception", "ilot-sim Sensors at " + address,
      [stub](grpc::ClientContext* ctx) { return stub->Sensors(ctx, v1::SubscribeRequest()); },
      [this](const v1::SensorInput& in) {
        std::lock_guard<std::mutex> lock(mu_);
        Accept(in, &follow_summary_);
      },
      [this](const grpc::Status&) {
        std::lock_guard<std::mutex> lock(mu_);
        Flush(&follow_summary_);  // the stream's last instant, as at the end of an Ingest
        rpc::Log("perception", "INFO",
                 absl::StrCat("followed Sensors stream ended: ", follow_summary_.accepted_frames(),
                              " frames, ", follow_summary_.accepted_joint_states(),
                              " joint states accepted, ", follow_summary_.rejected(), " rejected, ",
                              follow_summary_.grid_updates(), " grid updates"));
        follow_summary_.Clear();
      });
}

void PerceptionServiceImpl::Close() {
  if (follower_) follower_->Close();  // no more input, before the subscribers end
  people_.Close();
  std::lock_guard<std::mutex> lock(mu_);
  closed_ = true;
  cv_.notify_all();
}

}  // namespace ilot::perceptionsvc
