// lut-job: builds, caches and serves C-space LUTs over gRPC.
//   lut-job --cache DIR [--listen 127.0.0.1:50061] [--metrics-listen 127.0.0.1:9461]
//           [--worker PATH/TO/ilotctl]
#include <unistd.h>

#include <filesystem>

#include "build_metrics.h"
#include "ilot/rpc/server.h"
#include "job_manager.h"
#include "lut_job_service.h"

int main(int argc, char** argv) {
  ilot::rpc::BlockTerminationSignals();
  const ilot::cli::Args args(argv + 1, argv + argc);
  const auto cache = ilot::cli::Flag(args, "--cache");
  if (!cache) {
    std::fprintf(
        stderr,
        "usage: lut-job --cache DIR [--listen ADDR] [--metrics-listen ADDR] [--worker ILOTCTL]\n");
    return 2;
  }
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
  const std::string worker = ilot::cli::FlagOr(args, "--worker", self + "/ilotctl");
  if (::access(worker.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "lut-job: worker '%s' is not executable (--worker)\n", worker.c_str());
    return 2;
  }
  const auto options = ilot::rpc::ServerOptions::FromArgs(ilot::rpc::ports::kLutJob, args);
  auto registry = std::make_shared<prometheus::Registry>();
  ilot::lutjob::BuildMetrics build_metrics(*registry);  // outlives the manager
  ilot::lutjob::JobManagerOptions job_options;
  job_options.cache_dir = *cache;
  job_options.worker = {worker};
  job_options.on_build_end = build_metrics.Callback();
  auto jobs = ilot::lutjob::JobManager::Create(std::move(job_options));
  if (!jobs.ok()) {
    std::fprintf(stderr, "lut-job: %s (--cache)\n", std::string(jobs.status().message()).c_str());
    return 2;
  }
  ilot::lutjob::LutJobServiceImpl service(**jobs, *registry);
  auto server = ilot::rpc::Server::Start(options, {&service}, registry);
  if (!server.ok()) {
    std::fprintf(stderr, "lut-job: %s\n", std::string(server.status().message()).c_str());
    return 1;
  }
  const int sig = ilot::rpc::WaitForTerminationSignal();
  ilot::rpc::Log("lut-job", "INFO", "signal " + std::to_string(sig) + ": shutting down");
  (*server)->Shutdown();
  return 0;
}
