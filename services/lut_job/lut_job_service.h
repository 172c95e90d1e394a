// gRPC adapter of the lut-job service: validate -> convert -> JobManager -> convert. No algorithm.
#pragma once
#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/registry.h>

#include "ilot/v1/lut.grpc.pb.h"
#include "job_manager.h"

namespace ilot::lutjob {

class LutJobServiceImpl final : public v1::LutJobService::Service {
 public:
  LutJobServiceImpl(JobManager& jobs, prometheus::Registry& registry);

  grpc::Status SubmitBuild(grpc::ServerContext* ctx, const v1::SubmitBuildRequest* req,
                           v1::SubmitBuildResponse* resp) override;
  grpc::Status WatchJob(grpc::ServerContext* ctx, const v1::WatchJobRequest* req,
                        grpc::ServerWriter<v1::JobProgress>* writer) override;
  grpc::Status GetJob(grpc::ServerContext* ctx, const v1::GetJobRequest* req,
                      v1::JobProgress* resp) override;
  grpc::Status CancelJob(grpc::ServerContext* ctx, const v1::CancelJobRequest* req,
                         v1::JobProgress* resp) override;
  grpc::Status ListLuts(grpc::ServerContext* ctx, const v1::ListLutsRequest* req,
                        v1::ListLutsResponse* resp) override;
  grpc::Status GetLut(grpc::ServerContext* ctx, const v1::GetLutRequest* req,
                      v1::LutInfo* resp) override;

 private:
  JobManager& jobs_;
  prometheus::Counter& submitted_;
  prometheus::Counter& cache_hits_;
  prometheus::Counter& joined_;
  prometheus::Counter& cancelled_;
  prometheus::Gauge& running_;
};

}  // namespace ilot::lutjob
