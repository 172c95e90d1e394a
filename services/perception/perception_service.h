// gRPC adapter of the perception service: SensorInput stream -> validated scenario frames ->
// PerceptionRig (the semantic grid) -> GridDelta / PeopleUpdate to every subscriber.
// Validation and bookkeeping only; the grid does the perception.
//
// Source times are bounded by this machine's clock (the injected one): an input stamped more
// than `max_clock_skew_ns` ahead of it, or more than `max_input_age_ns` behind it, is refused
// (clock_skew) before any ordering check, so that one frame stamped in the far future cannot
// move the horizon past every later input (a refused input never moves it). Sources and
// perception must share a clock (NTP) to within the skew window; the age bound is wide because
// transport and a loaded simulator delay inputs (ilot-sim's stamps fall behind the clock by the
// debt it drops when overrun).
//
// Ordering. Every accepted input advances the horizon (its source time). An input older than
// its own sensor's last accepted one is out_of_order; one older than the horizon (another
// sensor or a joint state came later) is late: the grid cannot fuse into the past. Inputs
// stamped alike are gathered into one bundle and fused together when an input with a later
// stamp arrives or an Ingest stream ends. Threading: one mutex guards the rig and all state;
// any number of Ingest streams and subscribers may run at once.
//
// FollowSensors (perception --sim ADDR) subscribes to a SimService Sensors stream itself and
// feeds every message through the same path as Ingest (validation, ordering, bundling; the end
// of each stream flushes like the end of an Ingest stream), reconnecting with a backoff when
// the stream ends (rpc::StreamFollower).
#pragma once
#include <prometheus/counter.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <condition_variable>
#include <deque>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>

#include "frame_convert.h"
#include "ilot/rpc/latest_stream.h"
#include "ilot/rpc/stream_follower.h"
#include "ilot/scenario/perception_rig.h"
#include "ilot/util/clock.h"
#include "ilot/v1/perception.grpc.pb.h"
#include "ilot/v1/sim.grpc.pb.h"

namespace ilot::perceptionsvc {

struct PerceptionOptions {
  /// How far an input's source time may be ahead of the clock's unix time, ns
  /// (perception --max-clock-skew-s).
  std::int64_t max_clock_skew_ns = 2'000'000'000;
  /// How far it may be behind, ns (perception --max-input-age-s).
  std::int64_t max_input_age_ns = 60'000'000'000;
};

/// Whether every sensor has sent its frame stamped `stamp_ns` (`last_ns[i] == stamp_ns`): then
/// the bundle of that instant is fused at once, not when a later input arrives. (A sensor due at
/// another instant, or one whose frame was dropped, leaves the bundle to the next input: fusing
/// early could fuse one instant twice.)
bool BundleComplete(std::int64_t stamp_ns, std::span<const std::int64_t> last_ns);

class PerceptionServiceImpl final : public v1::PerceptionService::Service {
 public:
  /// `rig` must be built for `scenario`. `clock` stamps publish times, bounds source times and
  /// times the fusion; not owned, it must outlive this. @pre both bounds of `options` > 0.
  PerceptionServiceImpl(scenario::Scenario scenario, std::unique_ptr<scenario::PerceptionRig> rig,
                        prometheus::Registry& registry,
                        const util::Clock& clock = util::RealClock::Instance(),
                        PerceptionOptions options = {});

  grpc::Status Ingest(grpc::ServerContext* ctx, grpc::ServerReader<v1::SensorInput>* reader,
                      v1::IngestSummary* summary) override;
  grpc::Status GridUpdates(grpc::ServerContext* ctx, const v1::SubscribeRequest* req,
                           grpc::ServerWriter<v1::GridDelta>* writer) override;
  grpc::Status People(grpc::ServerContext* ctx, const v1::SubscribeRequest* req,
                      grpc::ServerWriter<v1::PeopleUpdate>* writer) override;
  grpc::Status GetStats(grpc::ServerContext* ctx, const v1::GetStatsRequest* req,
                        v1::PerceptionStats* resp) override;

  /// Follows the Sensors stream of the SimService on `channel` (`address` for the logs) until
  /// Close. Call at most once.
  void FollowSensors(std::shared_ptr<grpc::Channel> channel, const std::string& address);

  /// Stops following and ends the subscriber streams (shutdown).
  void Close();

  /// Deltas a subscriber may have queued before it is resynchronised with a snapshot.
  static constexpr std::size_t kMaxQueuedDeltas = 64;

 private:
  struct GridSubscriber {
    std::deque<std::shared_ptr<const v1::GridDelta>> queue;
    bool snapshot_due = true;
  };

  // All below with mu_ held.
  void Accept(const v1::SensorInput& in, v1::IngestSummary* summary);
  void Reject(const Rejection& r, v1::IngestSummary* summary);
  /// A clock_skew rejection when `stamp_ns` is outside the window around the clock's now.
  std::optional<Rejection> CheckSkew(std::int64_t stamp_ns, const std::string& what) const;
  /// Makes room for an input stamped `stamp_ns`: fuses the pending bundle if it is older.
  void FlushBefore(std::int64_t stamp_ns, v1::IngestSummary* summary);
  void Flush(v1::IngestSummary* summary);
  void Publish(const perception::GridUpdate& up);
  v1::GridDelta Snapshot() const;
  v1::PeopleUpdate PeopleNow() const;

  const util::Clock& clock_;
  const PerceptionOptions options_;
  std::mutex mu_;
  std::condition_variable cv_;
  scenario::Scenario scenario_;
  std::unique_ptr<scenario::PerceptionRig> rig_;
  v1::WorkspaceGrid grid_proto_;
  std::optional<sensors::SensorBundle> pending_;
  std::vector<std::int64_t> sensor_last_ns_;
  std::vector<std::uint64_t> sensor_accepted_;
  std::int64_t joints_last_ns_ = 0;
  std::int64_t horizon_ns_ = 0;
  std::int64_t fused_ns_ = 0;  // source time of the latest fused update
  std::uint64_t seq_ = 1;      // 1: the initial grid (background loaded, nothing fused)
  std::uint64_t people_seq_ = 1;
  std::uint64_t accepted_frames_ = 0, accepted_joints_ = 0, rejected_ = 0;
  std::map<std::string, std::uint64_t> rejected_by_reason_;
  std::list<GridSubscriber*> grid_subs_;
  rpc::LatestStream<v1::PeopleUpdate> people_;  // Publish under mu_
  bool closed_ = false;
  v1::IngestSummary follow_summary_;  // of the followed stream that runs (mu_)
  std::unique_ptr<rpc::StreamFollower<v1::SensorInput>> follower_;

  prometheus::Family<prometheus::Counter>& rejected_family_;
  prometheus::Family<prometheus::Counter>& accepted_family_;
  prometheus::Counter& resyncs_;
  prometheus::Histogram& fuse_ms_;
  prometheus::Family<prometheus::Histogram>& age_family_;
  prometheus::Histogram& age_sent_s_;
  prometheus::Histogram& age_received_s_;
  prometheus::Histogram& age_published_s_;
};

}  // namespace ilot::perceptionsvc
