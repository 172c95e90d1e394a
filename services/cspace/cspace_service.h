// gRPC adapter of the cspace service: GridDelta -> CSpaceProjection -> run-length CSpaceUpdate,
// answered on the Project stream and fanned out to every Subscribe stream (latest wins: each
// update carries the whole state). No algorithm here. FollowGrid (cspace --perception ADDR)
// subscribes to a PerceptionService GridUpdates stream itself and projects every delta through
// the same path as Project, reconnecting with a backoff (rpc::StreamFollower); a delta it
// refuses is counted and logged as on Project, and the stream goes on. A delta that carries a
// grid must carry the LUT's grid exactly (origin, cell, dims); one without a grid is taken as on
// the LUT's grid.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <map>
#include <mutex>

#include "ilot/cspace/cspace_projection.h"
#include "ilot/rpc/latest_stream.h"
#include "ilot/rpc/stream_follower.h"
#include "ilot/util/clock.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "ilot/v1/perception.grpc.pb.h"

namespace ilot::cspacesvc {

/// OK when a delta's grid is the LUT's grid: origin and cell size equal to within 1e-9 m (and
/// finite), the same dims; else InvalidArgument naming the first field that differs.
absl::Status MatchesLutGrid(const v1::WorkspaceGrid& delta_grid, const grid::WorkspaceGrid& lut);

class CSpaceServiceImpl final : public v1::CSpaceService::Service {
 public:
  /// `parts` maps part names to their ids in `projection`. `clock` stamps publish times and
  /// times the projection; not owned, it must outlive this.
  CSpaceServiceImpl(cspace::CSpaceProjection projection, std::string robot, std::string lut_hash,
                    std::map<std::string, int> parts, prometheus::Registry& registry,
                    const util::Clock& clock = util::RealClock::Instance());

  grpc::Status Project(grpc::ServerContext* ctx,
                       grpc::ServerReaderWriter<v1::CSpaceUpdate, v1::GridDelta>* stream) override;
  grpc::Status Subscribe(grpc::ServerContext* ctx, const v1::SubscribeCSpaceRequest* req,
                         grpc::ServerWriter<v1::CSpaceUpdate>* writer) override;
  grpc::Status SetPart(grpc::ServerContext* ctx, const v1::SetPartRequest* req,
                       v1::SetPartResponse* resp) override;
  grpc::Status GetInfo(grpc::ServerContext* ctx, const v1::GetCSpaceInfoRequest* req,
                       v1::CSpaceInfo* resp) override;

  /// Follows the GridUpdates stream of the PerceptionService on `channel` (`address` for the
  /// logs) until Close. Call at most once.
  void FollowGrid(std::shared_ptr<grpc::Channel> channel, const std::string& address);

  /// Stops following and ends the Subscribe streams (shutdown).
  void Close();

 private:
  /// Applies one delta and publishes the update (mu_ taken here), or an InvalidArgument status.
  absl::StatusOr<v1::CSpaceUpdate> ProjectAndPublish(const v1::GridDelta& delta);
  /// Applies one delta; returns the update to publish, or an InvalidArgument status.
  absl::StatusOr<v1::CSpaceUpdate> ApplyDelta(const v1::GridDelta& delta);
  /// The current state as an update (run-length C-grids, ilot/cspace/cspace_runs.h).
  absl::StatusOr<v1::CSpaceUpdate> MakeUpdate(const v1::StreamHeader* source, uint32_t changed,
                                              double ms);

  const util::Clock& clock_;
  std::mutex mu_;  // guards projection_, seq_; orders updates_.Publish
  cspace::CSpaceProjection projection_;
  std::string robot_, lut_hash_;
  std::map<std::string, int> parts_;
  uint64_t seq_ = 0;
  uint64_t last_source_seq_ = 0;
  rpc::LatestStream<v1::CSpaceUpdate> updates_;
  prometheus::Family<prometheus::Counter>& rejected_;
  prometheus::Counter& gaps_;
  prometheus::Histogram& project_ms_;
  std::unique_ptr<rpc::StreamFollower<v1::GridDelta>> follower_;
};

}  // namespace ilot::cspacesvc
