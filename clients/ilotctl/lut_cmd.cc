// ilotctl lut: build, merge, inspect and query C-space LUTs, locally or through lut-job.
//   ilotctl lut build --robot robots/baxter-right.yaml [--tool FILE]... [--grid ...] --out b.lut
//   ilotctl lut build --server 127.0.0.1:50061 --robot robots/baxter-right.yaml
//   ilotctl lut cancel --job job-3-1          (stops a lut-job build; ops only)
//   ilotctl lut info b.lut
//   ilotctl lut cobs --lut b.lut --cell 40,40,30 --out cobs.npy
#include <cstdio>
#include <filesystem>
#include <thread>

#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "ilot/lut/lut_file.h"
#include "ilot/lut/lut_request.h"
#include "ilot/npy/npy.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/grid_convert.h"
#include "ilot/rpc/ports.h"
#include "ilot/util/cli.h"
#include "ilot/util/progress.h"
#include "ilot/util/text_file.h"
#include "ilot/v1/lut.grpc.pb.h"

namespace ilot {
namespace {

int Fail(const absl::Status& st) {
  std::fprintf(stderr, "ilotctl lut: %s\n", std::string(st.message()).c_str());
  return st.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

std::string InfoJson(const lut::LutFile& f) {
  const auto& h = f.header();
  std::string dims;
  for (uint32_t i = 0; i < h.c_rank; ++i)
    dims += absl::StrFormat("%s%d", i ? "," : "", h.c_dims[i]);
  double build_s = -1;  // -1, 0: no side file (or an unreadable one, reported)
  int threads = 0;
  if (const absl::StatusOr<lut::SideFile> side = lut::ReadSideFile(f.path()); side.ok()) {
    build_s = side->build_seconds;
    threads = side->threads;
  } else if (side.status().code() != absl::StatusCode::kNotFound) {
    std::fprintf(stderr, "ilotctl lut: warning: %s\n",
                 std::string(side.status().message()).c_str());
  }
  return absl::StrFormat(
      "{\"robot\":\"%s\",\"content_hash\":\"%s\",\"format_version\":%d,\"builder\":\"%s\","
      "\"grid\":{\"origin_m\":[%.6g,%.6g,%.6g],\"cell_m\":%.6g,\"dims\":[%d,%d,%d]},"
      "\"wcells\":%d,\"cspace_dims\":[%s],\"ccells\":%d,\"shard\":[%d,%d],\"complete\":%s,"
      "\"nonempty_cells\":%d,\"runs\":%d,\"bytes\":%d,\"build_seconds\":%.3f,\"build_threads\":%d}",
      h.robot, f.content_hash_hex(), h.version, h.builder, h.grid_origin[0], h.grid_origin[1],
      h.grid_origin[2], h.grid_cell, h.grid_dims[0], h.grid_dims[1], h.grid_dims[2], h.wcells, dims,
      h.ccells, h.shard_begin, h.shard_end, f.complete() ? "true" : "false", h.nonempty_cells,
      h.total_runs, f.file_bytes(), build_s, threads);
}

// Local build (also the worker command of lut-job and of a Kubernetes Indexed Job).
int BuildLocal(const cli::Args& args) {
  auto in = lut::InputsFromArgs(args);
  if (!in.ok()) return Fail(in.status());
  const auto out = cli::Flag(args, "--out");
  if (!out) return Fail(absl::InvalidArgumentError("--out FILE is required"));
  lut::BuildOptions o;
  o.grid = in->grid;
  o.bodies = in->bodies;
  const absl::StatusOr<int> threads =
      cli::FlagInt(args, "--threads",
                   static_cast<int>(std::max(1u, std::thread::hardware_concurrency())), 1, 1024);
  if (!threads.ok()) return Fail(threads.status());
  o.threads = *threads;
  if (auto s = cli::Flag(args, "--shard")) {
    auto sh = lut::ParseShard(*s);
    if (!sh.ok()) return Fail(sh.status());
    std::tie(o.shard_index, o.shard_count) = *sh;
  }
  util::Progress progress;
  o.progress = &progress;
  absl::StatusOr<lut::BuildStats> stats;
  const bool lines = cli::HasFlag(args, "--progress-lines");  // machine-readable, for lut-job
  {
    std::atomic<bool> stop{false};
    std::thread reporter;
    std::unique_ptr<util::ProgressBar> bar;
    if (lines) {
      reporter = std::thread([&] {
        while (!stop.load()) {
          std::printf("progress %llu %llu\n", static_cast<unsigned long long>(progress.done()),
                      static_cast<unsigned long long>(progress.total()));
          std::fflush(stdout);
          std::this_thread::sleep_for(std::chrono::milliseconds(250));
        }
      });
    } else {
      bar = std::make_unique<util::ProgressBar>(progress, "LUT " + in->robot.name());
    }
    stats = lut::BuildLut(in->robot, o, *out);
    stop.store(true);
    if (reporter.joinable()) reporter.join();
  }
  if (!stats.ok()) return Fail(stats.status());
  if (auto st = lut::WriteSideFile(*out, *stats); !st.ok()) return Fail(st);
  auto f = lut::LutFile::Open(*out);
  if (!f.ok()) return Fail(f.status());
  std::printf("%s%s\n", lines ? "done " : "", InfoJson(*f).c_str());
  return 0;
}

// The lut-job stub with the caller's credentials (default identity ops); nullptr, with the
// reason printed, when they cannot be loaded.
std::unique_ptr<v1::LutJobService::Stub> Stub(const cli::Args& args, const std::string& server) {
  auto channel = rpc::ChannelFromArgs(args, server, "ops");
  if (!channel.ok()) {
    std::fprintf(stderr, "ilotctl lut: %s\n", std::string(channel.status().message()).c_str());
    return nullptr;
  }
  return v1::LutJobService::NewStub(*channel);
}

std::string ProgressJson(const v1::JobProgress& p) {
  return absl::StrFormat(
      "{\"job_id\":\"%s\",\"content_hash\":\"%s\",\"state\":\"%s\",\"fraction\":%.4f,"
      "\"cells_per_second\":%.0f,\"eta_seconds\":%.1f,\"error\":\"%s\",\"path\":\"%s\","
      "\"runs\":%d,\"bytes\":%d,\"build_seconds\":%.3f}",
      p.job_id(), p.content_hash(), v1::JobProgress::State_Name(p.state()), p.fraction(),
      p.cells_per_second(), p.eta_seconds(), p.error(), p.lut().path(), p.lut().runs(),
      p.lut().file_bytes(), p.lut().build_seconds());
}

int BuildRemote(const cli::Args& args, const std::string& server) {
  const auto robot = cli::Flag(args, "--robot");
  if (!robot) return Fail(absl::InvalidArgumentError("--robot FILE is required"));
  v1::SubmitBuildRequest req;
  absl::StatusOr<std::string> text = util::ReadTextFile(*robot);
  if (!text.ok()) return Fail(text.status());
  req.set_robot_yaml(*std::move(text));
  for (size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] != "--tool") continue;
    text = util::ReadTextFile(args[i + 1]);
    if (!text.ok()) return Fail(text.status());
    req.add_part_yaml(*std::move(text));
  }
  if (auto g = cli::Flag(args, "--grid")) {
    auto grid = grid::ParseGrid(*g);
    if (!grid.ok()) return Fail(grid.status());
    rpc::ToProto(*grid, req.mutable_grid());
  }
  const std::string bodies = cli::FlagOr(args, "--bodies", "all");
  req.set_bodies(bodies == "robot"   ? v1::SubmitBuildRequest::BODIES_ROBOT
                 : bodies == "parts" ? v1::SubmitBuildRequest::BODIES_PARTS
                                     : v1::SubmitBuildRequest::BODIES_ROBOT_AND_PARTS);
  const absl::StatusOr<int> shards = cli::FlagInt(args, "--shards", 2, 1, 1024);
  if (!shards.ok()) return Fail(shards.status());
  req.set_shards(static_cast<uint32_t>(*shards));
  auto stub = Stub(args, server);
  if (!stub) return 2;
  v1::SubmitBuildResponse resp;
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(30));
    const auto s = stub->SubmitBuild(&ctx, req, &resp);
    if (!s.ok()) return Fail(rpc::ToAbsl(s));
  }
  std::fprintf(stderr, "job %s (LUT %s)%s%s\n", resp.job_id().c_str(), resp.content_hash().c_str(),
               resp.cached() ? ": already cached" : "",
               resp.joined() ? ": joined a running build" : "");
  if (cli::HasFlag(args, "--no-wait")) {
    std::printf("{\"job_id\":\"%s\",\"content_hash\":\"%s\",\"cached\":%s}\n",
                resp.job_id().c_str(), resp.content_hash().c_str(),
                resp.cached() ? "true" : "false");
    return 0;
  }
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::hours(6));
  v1::WatchJobRequest wreq;
  wreq.set_job_id(resp.job_id());
  auto reader = stub->WatchJob(&ctx, wreq);
  v1::JobProgress p;
  util::Progress shown;
  {
    util::ProgressBar bar(shown, "LUT job");
    while (reader->Read(&p)) {
      shown.SetTotal(p.cells_total());
      shown.Add(p.cells_done() - std::min<uint64_t>(p.cells_done(), shown.done()));
    }
  }
  const auto s = reader->Finish();
  if (!s.ok()) return Fail(rpc::ToAbsl(s));
  std::printf("%s\n", ProgressJson(p).c_str());
  return p.state() == v1::JobProgress::STATE_DONE ? 0 : 1;
}

int Status(const cli::Args& args, const std::string& server) {
  const auto job = cli::Flag(args, "--job");
  if (!job) return Fail(absl::InvalidArgumentError("--job ID is required"));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::seconds(10));
  v1::GetJobRequest req;
  req.set_job_id(*job);
  v1::JobProgress p;
  auto stub = Stub(args, server);
  if (!stub) return 2;
  const auto s = stub->GetJob(&ctx, req, &p);
  if (!s.ok()) return Fail(rpc::ToAbsl(s));
  std::printf("%s\n", ProgressJson(p).c_str());
  return 0;
}

int Cancel(const cli::Args& args, const std::string& server) {
  const auto job = cli::Flag(args, "--job");
  if (!job || job->empty()) return Fail(absl::InvalidArgumentError("--job ID is required"));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::seconds(10));
  v1::CancelJobRequest req;
  req.set_job_id(*job);
  v1::JobProgress p;
  auto stub = Stub(args, server);
  if (!stub) return 2;
  const auto s = stub->CancelJob(&ctx, req, &p);
  if (!s.ok()) return Fail(rpc::ToAbsl(s));
  std::printf("%s\n", ProgressJson(p).c_str());
  return 0;
}

int List(const cli::Args& args, const std::string& server) {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::seconds(10));
  v1::ListLutsResponse resp;
  auto stub = Stub(args, server);
  if (!stub) return 2;
  const auto s = stub->ListLuts(&ctx, {}, &resp);
  if (!s.ok()) return Fail(rpc::ToAbsl(s));
  std::printf("[");
  for (int i = 0; i < resp.luts_size(); ++i) {
    const auto& l = resp.luts(i);
    std::printf(
        "%s{\"content_hash\":\"%s\",\"robot\":\"%s\",\"path\":\"%s\",\"runs\":%llu,\"bytes\":%llu,"
        "\"build_seconds\":%.3f}",
        i ? "," : "", l.content_hash().c_str(), l.robot().c_str(), l.path().c_str(),
        static_cast<unsigned long long>(l.runs()), static_cast<unsigned long long>(l.file_bytes()),
        l.build_seconds());
  }
  std::printf("]\n");
  return 0;
}

int Cobs(const cli::Args& args) {
  const auto path = cli::Flag(args, "--lut");
  const auto cell = cli::Flag(args, "--cell");
  const auto out = cli::Flag(args, "--out");
  if (!path || !cell || !out)
    return Fail(
        absl::InvalidArgumentError("usage: lut cobs --lut FILE --cell i,j,k --out FILE.npy"));
  auto f = lut::LutFile::Open(*path);
  if (!f.ok()) return Fail(f.status());
  const std::vector<std::string> ijk = absl::StrSplit(*cell, ',');
  const auto g = f->grid();
  int v[3] = {-1, -1, -1};
  for (size_t i = 0; i < ijk.size() && i < 3; ++i) {
    const absl::StatusOr<int64_t> n = cli::ParseInt(ijk[i], "--cell", 0, 1 << 20);
    if (!n.ok()) return Fail(n.status());
    v[i] = static_cast<int>(*n);
  }
  if (ijk.size() != 3 || v[0] < 0 || v[1] < 0 || v[2] < 0 || v[0] >= g.dims[0] ||
      v[1] >= g.dims[1] || v[2] >= g.dims[2]) {
    return Fail(absl::InvalidArgumentError(
        absl::StrFormat("--cell '%s': expected i,j,k inside the grid %dx%dx%d", *cell, g.dims[0],
                        g.dims[1], g.dims[2])));
  }
  const uint64_t flat = static_cast<uint64_t>(g.Flat(v[0], v[1], v[2]));
  if (flat < f->header().shard_begin || flat >= f->header().shard_end) {
    return Fail(absl::InvalidArgumentError("--cell is outside this shard file"));
  }
  std::vector<uint8_t> grid(f->header().ccells, 0);
  uint64_t n = 0;
  f->ForEachRun(flat, [&](uint32_t s, uint32_t l) {
    std::fill(grid.begin() + s, grid.begin() + s + l, 1);
    n += l;
  });
  std::vector<int64_t> shape;
  for (int d : f->cspace_dims()) shape.push_back(d);
  if (auto st = npy::WriteNpy(*out, "uint8", shape, grid.data()); !st.ok()) return Fail(st);
  std::printf("{\"cell\":[%d,%d,%d],\"flat\":%llu,\"colliding_ccells\":%llu,\"out\":\"%s\"}\n",
              v[0], v[1], v[2], static_cast<unsigned long long>(flat),
              static_cast<unsigned long long>(n), out->c_str());
  return 0;
}

int RunLut(const cli::Args& args) {
  const auto pos = cli::Positionals(args, {"--progress-lines", "--no-wait"});
  const std::string sub = pos.empty() ? "" : pos[0];
  // --server takes an address or a service name of the port table; status and list default to
  // lut-job's address, build without --server builds locally.
  const auto server = cli::Flag(args, "--server");
  const std::string lut_job =
      server ? rpc::ports::ResolveAddress(*server) : rpc::ports::kLutJob.listen();
  if (sub == "build") return server ? BuildRemote(args, lut_job) : BuildLocal(args);
  if (sub == "status") return Status(args, lut_job);
  if (sub == "cancel") return Cancel(args, lut_job);
  if (sub == "list") return List(args, lut_job);
  if (sub == "info" && pos.size() == 2) {
    auto f = lut::LutFile::Open(pos[1]);
    if (!f.ok()) return Fail(f.status());
    std::printf("%s\n", InfoJson(*f).c_str());
    return 0;
  }
  if (sub == "merge") {
    const auto out = cli::Flag(args, "--out");
    if (!out || pos.size() < 2)
      return Fail(absl::InvalidArgumentError("usage: lut merge --out FILE SHARD..."));
    const std::vector<std::string> shards(pos.begin() + 1, pos.end());
    if (auto st = lut::MergeLutShards(shards, *out); !st.ok()) return Fail(st);
    auto f = lut::LutFile::Open(*out);
    if (!f.ok()) return Fail(f.status());
    std::printf("%s\n", InfoJson(*f).c_str());
    return 0;
  }
  if (sub == "cobs") return Cobs(args);
  std::fprintf(stderr,
               "usage: ilotctl lut build --robot FILE [--tool FILE]... [--bodies all|robot|parts]\n"
               "                         [--grid ox,oy,oz,cell,nx,ny,nz] [--threads N] [--shard "
               "i/N] --out FILE\n"
               "       ilotctl lut build --server ADDR --robot FILE [--tool FILE]... [--grid ...] "
               "[--shards N] [--no-wait]\n"
               "       ilotctl lut status [--server ADDR] --job ID\n"
               "       ilotctl lut cancel [--server ADDR] --job ID   (ops only)\n"
               "       ilotctl lut list [--server ADDR]\n"
               "       ilotctl lut info FILE\n"
               "       ilotctl lut merge --out FILE SHARD...\n"
               "       ilotctl lut cobs --lut FILE --cell i,j,k --out FILE.npy\n"
               "ADDR is host:port or a service name (lut-job = %s)\n"
               "with --server, credentials: %s [--identity NAME] (default identity ops)\n",
               rpc::ports::kLutJob.listen().c_str(), rpc::Security::Usage());
  return 2;
}

const cli::Registrar kReg{"lut", "build, merge, inspect and query C-space LUTs", &RunLut};

}  // namespace
}  // namespace ilot
