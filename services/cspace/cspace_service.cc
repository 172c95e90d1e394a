#include "cspace_service.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "ilot/cspace/cspace_runs.h"
#include "ilot/cspace/label_policy.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/grid_convert.h"
#include "ilot/rpc/grid_follower.h"
#include "ilot/rpc/server.h"

namespace ilot::cspacesvc {
namespace {

absl::Status SetRuns(std::span<const uint8_t> grid,
                     google::protobuf::RepeatedField<uint32_t>* out) {
  auto runs = cspace::EncodeRuns(grid);
  if (!runs.ok()) return runs.status();
  out->Assign(runs->begin(), runs->end());
  return absl::OkStatus();
}

// Both values finite and equal to within 1e-9 m (the grid is written from the same doubles; a
// text round trip through a --grid flag may leave the last bits).
bool SameLength(double a, double b) { return std::isfinite(a) && std::abs(a - b) <= 1e-9; }

}  // namespace

absl::Status MatchesLutGrid(const v1::WorkspaceGrid& p, const grid::WorkspaceGrid& lut) {
  auto differs = [](const char* field, double got, double want) {
    return absl::InvalidArgumentError(
        absl::StrCat("delta grid.", field, " = ", got, " differs from the LUT's ", want));
  };
  const double origin[3] = {p.origin_m().x(), p.origin_m().y(), p.origin_m().z()};
  const char* origin_names[3] = {"origin_m.x", "origin_m.y", "origin_m.z"};
  for (int a = 0; a < 3; ++a) {
    if (!SameLength(origin[a], lut.origin_0[a]))
      return differs(origin_names[a], origin[a], lut.origin_0[a]);
  }
  if (!SameLength(p.cell_m(), lut.cell_m)) return differs("cell_m", p.cell_m(), lut.cell_m);
  const uint32_t dims[3] = {p.nx(), p.ny(), p.nz()};
  const char* dim_names[3] = {"nx", "ny", "nz"};
  for (int a = 0; a < 3; ++a) {
    if (dims[a] != static_cast<uint32_t>(lut.dims[a]))
      return differs(dim_names[a], dims[a], lut.dims[a]);
  }
  return absl::OkStatus();
}

CSpaceServiceImpl::CSpaceServiceImpl(cspace::CSpaceProjection projection, std::string robot,
                                     std::string lut_hash, std::map<std::string, int> parts,
                                     prometheus::Registry& registry, const util::Clock& clock)
    : clock_(clock),
      projection_(std::move(projection)),
      robot_(std::move(robot)),
      lut_hash_(std::move(lut_hash)),
      parts_(std::move(parts)),
      rejected_(prometheus::BuildCounter()
                    .Name("ilot_cspace_rejected_deltas_total")
                    .Help("Grid deltas rejected, by reason")
                    .Register(registry)),
      gaps_(prometheus::BuildCounter()
                .Name("ilot_cspace_source_gaps_total")
                .Help("Grid deltas whose source sequence skipped numbers")
                .Register(registry)
                .Add({})),
      project_ms_(prometheus::BuildHistogram()
                      .Name("ilot_cspace_project_ms")
                      .Help("Time to project one delta (ms)")
                      .Register(registry)
                      .Add({}, prometheus::Histogram::BucketBoundaries{0.1, 0.25, 0.5, 1, 2, 5, 10,
                                                                       20, 50})) {}

absl::StatusOr<v1::CSpaceUpdate> CSpaceServiceImpl::MakeUpdate(const v1::StreamHeader* source,
                                                               uint32_t changed, double ms) {
  v1::CSpaceUpdate u;
  u.mutable_header()->set_sequence(++seq_);
  u.mutable_header()->set_publish_time_unix_ns(clock_.UnixNs());
  if (source != nullptr) {
    *u.mutable_source() = *source;
    u.mutable_header()->set_source_time_unix_ns(source->source_time_unix_ns());
  }
  for (int d : projection_.cspace_dims()) u.add_dims(static_cast<uint32_t>(d));
  if (auto st = SetRuns(projection_.obstacle(), u.mutable_obstacle_runs()); !st.ok()) return st;
  if (auto st = SetRuns(projection_.human(), u.mutable_human_runs()); !st.ok()) return st;
  u.set_changed_ccells(changed);
  u.set_project_ms(ms);
  return u;
}

absl::StatusOr<v1::CSpaceUpdate> CSpaceServiceImpl::ApplyDelta(const v1::GridDelta& delta) {
  const auto& g = projection_.grid();
  auto reject = [&](const std::string& reason, const std::string& msg) {
    rejected_.Add({{"reason", reason}}).Increment();
    rpc::Log("cspace", "WARN", "rejected delta: " + msg);
    return absl::InvalidArgumentError(msg);
  };
  if (delta.has_grid()) {
    if (auto st = MatchesLutGrid(delta.grid(), g); !st.ok()) {
      return reject("grid", std::string(st.message()));
    }
  }
  auto cells = cspace::ProjectionCells(
      std::span<const uint32_t>(delta.cells().data(), static_cast<size_t>(delta.cells_size())),
      delta.labels(), g.Cells());
  if (!cells.ok()) return reject("cells", std::string(cells.status().message()));
  const int64_t t0 = clock_.MonotonicNs();
  const absl::Status st =
      delta.snapshot() ? projection_.Rebuild(*cells) : projection_.Apply(*cells);
  if (!st.ok()) return reject("apply", std::string(st.message()));
  const uint32_t changed = static_cast<uint32_t>(projection_.Publish().size());
  const double ms = clock_.MsSince(t0);
  project_ms_.Observe(ms);
  const uint64_t s = delta.header().sequence();
  if (s != 0 && last_source_seq_ != 0 && s != last_source_seq_ + 1) gaps_.Increment();
  if (s != 0) last_source_seq_ = s;
  return MakeUpdate(&delta.header(), changed, ms);
}

absl::StatusOr<v1::CSpaceUpdate> CSpaceServiceImpl::ProjectAndPublish(const v1::GridDelta& delta) {
  std::lock_guard<std::mutex> lock(mu_);
  auto r = ApplyDelta(delta);
  if (r.ok()) updates_.Publish(*r);
  return r;
}

grpc::Status CSpaceServiceImpl::Project(
    grpc::ServerContext* ctx, grpc::ServerReaderWriter<v1::CSpaceUpdate, v1::GridDelta>* stream) {
  v1::GridDelta delta;
  while (!ctx->IsCancelled() && stream->Read(&delta)) {
    auto u = ProjectAndPublish(delta);
    if (!u.ok()) return rpc::ToGrpc(u.status());  // nothing applied: the state is unchanged
    if (!stream->Write(*u)) break;
  }
  return grpc::Status::OK;
}

void CSpaceServiceImpl::FollowGrid(std::shared_ptr<grpc::Channel> channel,
                                   const std::string& address) {
  follower_ = rpc::FollowGridUpdates("cspace", std::move(channel), address,
                                     [this](const v1::GridDelta& delta) {
                                       // A refused delta is counted and logged; go on.
                                       (void)ProjectAndPublish(delta);
                                     });
}

grpc::Status CSpaceServiceImpl::Subscribe(grpc::ServerContext* ctx,
                                          const v1::SubscribeCSpaceRequest*,
                                          grpc::ServerWriter<v1::CSpaceUpdate>* writer) {
  std::unique_ptr<rpc::LatestStream<v1::CSpaceUpdate>::Subscription> sub;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto current = MakeUpdate(nullptr, 0, 0);
    if (!current.ok()) return rpc::ToGrpc(current.status());
    sub = updates_.Subscribe(*std::move(current));  // the current state first
  }
  return updates_.Serve(ctx, writer, std::move(sub));
}

grpc::Status CSpaceServiceImpl::SetPart(grpc::ServerContext*, const v1::SetPartRequest* req,
                                        v1::SetPartResponse* resp) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = parts_.find(req->part());
  if (it == parts_.end()) return {grpc::StatusCode::NOT_FOUND, "no part '" + req->part() + "'"};
  if (auto st = projection_.SetPartEnabled(it->second, req->enabled()); !st.ok())
    return rpc::ToGrpc(st);
  const uint32_t changed = static_cast<uint32_t>(projection_.Publish().size());
  auto u = MakeUpdate(nullptr, changed, 0);
  if (!u.ok()) return rpc::ToGrpc(u.status());
  updates_.Publish(*std::move(u));
  for (const auto& [name, id] : parts_) {
    if (projection_.PartEnabled(id)) resp->add_enabled_parts(name);
  }
  return grpc::Status::OK;
}

grpc::Status CSpaceServiceImpl::GetInfo(grpc::ServerContext*, const v1::GetCSpaceInfoRequest*,
                                        v1::CSpaceInfo* resp) {
  std::lock_guard<std::mutex> lock(mu_);
  resp->set_lut_content_hash(lut_hash_);
  resp->set_robot(robot_);
  const auto& g = projection_.grid();
  rpc::ToProto(g, resp->mutable_grid());
  for (int d : projection_.cspace_dims()) resp->add_dims(static_cast<uint32_t>(d));
  for (const auto& [name, id] : parts_) {
    resp->add_parts(name);
    if (projection_.PartEnabled(id)) resp->add_enabled_parts(name);
  }
  resp->set_updates(seq_);
  return grpc::Status::OK;
}

void CSpaceServiceImpl::Close() {
  if (follower_) follower_->Close();  // no more input, before the subscribers end
  updates_.Close();
}

}  // namespace ilot::cspacesvc
