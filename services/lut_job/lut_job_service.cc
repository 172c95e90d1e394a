#include "lut_job_service.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/grid_convert.h"

namespace ilot::lutjob {
namespace {

void ToProto(const LutSummary& s, v1::LutInfo* p) {
  p->set_content_hash(s.content_hash);
  p->set_path(s.path);
  p->set_robot(s.robot);
  rpc::ToProto(s.grid, p->mutable_grid());
  for (int d : s.cspace_dims) p->add_cspace_dims(static_cast<uint32_t>(d));
  p->set_runs(s.runs);
  p->set_file_bytes(s.file_bytes);
  p->set_build_seconds(s.build_seconds);
  p->set_format_version(lut::kFormatVersion);
}

void ToProto(const JobSnapshot& s, v1::JobProgress* p) {
  p->set_job_id(s.id);
  p->set_content_hash(s.content_hash);
  switch (s.state) {
    case JobState::kRunning:
      p->set_state(v1::JobProgress::STATE_RUNNING);
      break;
    case JobState::kMerging:
      p->set_state(v1::JobProgress::STATE_MERGING);
      break;
    case JobState::kDone:
      p->set_state(v1::JobProgress::STATE_DONE);
      break;
    case JobState::kFailed:
      p->set_state(v1::JobProgress::STATE_FAILED);
      break;
  }
  p->set_cells_done(s.cells_done);
  p->set_cells_total(s.cells_total);
  p->set_fraction(
      s.cells_total ? static_cast<double>(s.cells_done) / static_cast<double>(s.cells_total) : 0);
  p->set_cells_per_second(s.cells_per_second);
  p->set_eta_seconds(s.eta_seconds);
  p->set_error(s.error);
  if (s.lut) ToProto(*s.lut, p->mutable_lut());
}

bool Finished(const JobSnapshot& s) {
  return s.state == JobState::kDone || s.state == JobState::kFailed;
}

}  // namespace

LutJobServiceImpl::LutJobServiceImpl(JobManager& jobs, prometheus::Registry& registry)
    : jobs_(jobs),
      submitted_(prometheus::BuildCounter()
                     .Name("ilot_lut_jobs_submitted_total")
                     .Help("SubmitBuild calls accepted")
                     .Register(registry)
                     .Add({})),
      cache_hits_(prometheus::BuildCounter()
                      .Name("ilot_lut_cache_hits_total")
                      .Help("Requests answered from the LUT cache")
                      .Register(registry)
                      .Add({})),
      joined_(prometheus::BuildCounter()
                  .Name("ilot_lut_jobs_joined_total")
                  .Help("Requests that joined an identical running build")
                  .Register(registry)
                  .Add({})),
      cancelled_(prometheus::BuildCounter()
                     .Name("ilot_lut_jobs_cancelled_total")
                     .Help("CancelJob calls that stopped a job")
                     .Register(registry)
                     .Add({})),
      running_(prometheus::BuildGauge()
                   .Name("ilot_lut_jobs_running")
                   .Help("Builds in progress")
                   .Register(registry)
                   .Add({})) {}

grpc::Status LutJobServiceImpl::SubmitBuild(grpc::ServerContext*, const v1::SubmitBuildRequest* req,
                                            v1::SubmitBuildResponse* resp) {
  BuildRequest r;
  r.robot_yaml = req->robot_yaml();
  r.part_yaml.assign(req->part_yaml().begin(), req->part_yaml().end());
  if (req->has_grid()) {
    auto g = rpc::CheckedFromProto(req->grid());
    if (!g.ok()) return rpc::ToGrpc(g.status());
    r.grid = *g;
  }
  switch (req->bodies()) {
    case v1::SubmitBuildRequest::BODIES_ROBOT_AND_PARTS:
      r.bodies = {true, true};
      break;
    case v1::SubmitBuildRequest::BODIES_ROBOT:
      r.bodies = {true, false};
      break;
    case v1::SubmitBuildRequest::BODIES_PARTS:
      r.bodies = {false, true};
      break;
    default:  // an enum value this build does not know (proto3 keeps it): not a default
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrCat("bodies: unknown value ", static_cast<int>(req->bodies()),
                           " (BODIES_ROBOT_AND_PARTS, BODIES_ROBOT, BODIES_PARTS)")};
  }
  if (req->shards() > 64) {
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("shards: ", req->shards(), " is outside 1..64 (0: the default, 2)")};
  }
  r.shards = req->shards() == 0 ? 2 : static_cast<int>(req->shards());
  auto res = jobs_.Submit(r);
  if (!res.ok()) return rpc::ToGrpc(res.status());
  submitted_.Increment();
  if (res->cached) cache_hits_.Increment();
  if (res->joined) joined_.Increment();
  running_.Set(jobs_.running_jobs());
  resp->set_job_id(res->job_id);
  resp->set_content_hash(res->content_hash);
  resp->set_cached(res->cached);
  resp->set_joined(res->joined);
  return grpc::Status::OK;
}

grpc::Status LutJobServiceImpl::WatchJob(grpc::ServerContext* ctx, const v1::WatchJobRequest* req,
                                         grpc::ServerWriter<v1::JobProgress>* writer) {
  uint64_t seen = 0;
  while (!ctx->IsCancelled()) {
    auto snap = jobs_.WaitChange(req->job_id(), seen, std::chrono::milliseconds(500));
    if (!snap.ok()) return rpc::ToGrpc(snap.status());
    if (snap->version > seen) {
      seen = snap->version;
      v1::JobProgress p;
      ToProto(*snap, &p);
      if (!writer->Write(p)) return grpc::Status(grpc::StatusCode::CANCELLED, "client went away");
    }
    if (Finished(*snap)) {
      running_.Set(jobs_.running_jobs());
      return grpc::Status::OK;
    }
  }
  return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
}

grpc::Status LutJobServiceImpl::GetJob(grpc::ServerContext*, const v1::GetJobRequest* req,
                                       v1::JobProgress* resp) {
  auto snap = jobs_.Get(req->job_id());
  if (!snap.ok()) return rpc::ToGrpc(snap.status());
  ToProto(*snap, resp);
  return grpc::Status::OK;
}

grpc::Status LutJobServiceImpl::CancelJob(grpc::ServerContext*, const v1::CancelJobRequest* req,
                                          v1::JobProgress* resp) {
  if (auto st = jobs_.Cancel(req->job_id()); !st.ok()) return rpc::ToGrpc(st);
  auto snap = jobs_.Get(req->job_id());
  if (!snap.ok()) return rpc::ToGrpc(snap.status());
  cancelled_.Increment();
  ToProto(*snap, resp);
  return grpc::Status::OK;
}

grpc::Status LutJobServiceImpl::ListLuts(grpc::ServerContext*, const v1::ListLutsRequest*,
                                         v1::ListLutsResponse* resp) {
  for (const auto& s : jobs_.List()) ToProto(s, resp->add_luts());
  return grpc::Status::OK;
}

grpc::Status LutJobServiceImpl::GetLut(grpc::ServerContext*, const v1::GetLutRequest* req,
                                       v1::LutInfo* resp) {
  auto s = jobs_.Lookup(req->content_hash());
  if (!s.ok()) return rpc::ToGrpc(s.status());
  ToProto(*s, resp);
  return grpc::Status::OK;
}

}  // namespace ilot::lutjob
