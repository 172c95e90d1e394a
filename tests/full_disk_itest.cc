// A full disk under the mission database and under lut-job's LUT cache: each on a small tmpfs of
// its own (mounted by the test; it runs as root in CI; skipped with a message where mounting is
// not allowed), filled to the last byte by a filler file while the service runs.
//  - mission: Submit fails with a clear error ("database or disk is full"), nothing half-stored:
//    the service keeps serving reads (Get, List, health), takes missions again once space is
//    freed, and the database passes `PRAGMA integrity_check` with every accepted mission there
//    after a restart;
//  - lut-job: the build fails with the cause ("No space left on device"), no file is left under
//    a LUT's name or as a temporary, the service keeps serving, and the same build succeeds once
//    space is freed (the LUT passes its checksums).
#include <gtest/gtest.h>
#include <sys/statvfs.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "grpc/health/v1/health.grpc.pb.h"
#include "ilot/lut/lut_file.h"
#include "ilot/rpc/client.h"
#include "ilot/util/subprocess.h"
#include "ilot/util/text_file.h"
#include "ilot/v1/lut.grpc.pb.h"
#include "ilot/v1/mission.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

namespace fs = std::filesystem;
using std::chrono::seconds;

int Run(const std::vector<std::string>& argv) {
  util::SpawnOptions o;
  o.err = util::Stream::kFile;
  o.err_path = "/dev/null";
  auto p = util::Subprocess::Spawn(argv, o);
  return p.ok() ? p->Wait().exit_code() : -1;
}

// A tmpfs of `bytes` at a fresh directory, unmounted at the end.
class SmallDisk {
 public:
  SmallDisk(const std::string& name, const std::string& size) {
    dir_ = testing::FreshTempDir(name) + "/mnt";
    fs::create_directories(dir_);
    mounted_ = Run({"/usr/bin/mount", "-t", "tmpfs", "-o", "size=" + size, "tmpfs", dir_}) == 0;
  }
  ~SmallDisk() {
    if (mounted_) Run({"/usr/bin/umount", "-l", dir_});
  }
  bool mounted() const { return mounted_; }
  const std::string& dir() const { return dir_; }
  // Fills the filesystem to the last byte with `filler`.
  void Fill() {
    std::ofstream out(dir_ + "/filler", std::ios::binary);
    const std::string block(4096, 'f');
    while (out.write(block.data(), block.size())) {
    }
    out.close();
    std::FILE* f = std::fopen((dir_ + "/filler").c_str(), "ab");  // the last partial block
    if (f != nullptr) {
      while (std::fputc('f', f) != EOF && std::fflush(f) == 0) {
      }
      std::fclose(f);
    }
  }
  void Free() { fs::remove(dir_ + "/filler"); }
  uint64_t free_bytes() const {
    struct statvfs s {};
    return ::statvfs(dir_.c_str(), &s) == 0 ? uint64_t{s.f_bavail} * s.f_frsize : 0;
  }

 private:
  std::string dir_;
  bool mounted_ = false;
};

v1::SubmitMissionRequest Mission(int n) {
  v1::SubmitMissionRequest req;
  for (int t = 0; t < 20; ++t) {
    auto* task = req.add_tasks();
    task->mutable_pick()->set_station("pick");
    task->mutable_place()->set_station("place");
  }
  req.set_idempotency_key("disk-" + std::to_string(n));
  req.set_description(std::string(200, 'd'));
  return req;
}

grpc::Status Submit(v1::MissionService::Stub& stub, int n, uint64_t* id = nullptr) {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(10));
  v1::SubmitMissionResponse resp;
  grpc::Status st = stub.Submit(&ctx, Mission(n), &resp);
  if (id) *id = resp.mission().id();
  return st;
}

std::vector<uint64_t> ListIds(v1::MissionService::Stub& stub) {
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(5));
  v1::ListMissionsResponse resp;
  EXPECT_TRUE(stub.List(&ctx, {}, &resp).ok());
  std::vector<uint64_t> ids;
  for (const auto& m : resp.missions()) ids.push_back(m.id());
  return ids;
}

bool Serving(const std::string& address) {
  auto health = ::grpc::health::v1::Health::NewStub(testing::Channel(address));
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, seconds(5));
  ::grpc::health::v1::HealthCheckResponse resp;
  return health->Check(&ctx, {}, &resp).ok() &&
         resp.status() == ::grpc::health::v1::HealthCheckResponse::SERVING;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

TEST(FullDisk, MissionDatabase) {
  SmallDisk disk("full_disk_mission", "2m");
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (not root?): test skipped";
  const std::string db = disk.dir() + "/cell.db";
  testing::CellConfig config;
  config.scenario = "scenarios/scara-table.yaml";
  config.db = db;
  config.sim = false;
  config.perception = false;
  config.cspace = false;
  config.planning = false;
  config.safety_monitor = false;
  config.safety_address = "127.0.0.1:1";
  config.mission_args = {"--submit-burst", "1000"};
  testing::CellProcesses cell(config);
  ASSERT_TRUE(cell.Start()) << cell.Logs();
  auto stub = v1::MissionService::NewStub(testing::Channel(cell.mission->address(), "ops"));
  std::vector<uint64_t> accepted;
  int n = 0;
  for (; n < 3; ++n) {
    uint64_t id = 0;
    ASSERT_TRUE(Submit(*stub, n, &id).ok());
    accepted.push_back(id);
  }
  disk.Fill();
  EXPECT_LT(disk.free_bytes(), 4096u);
  grpc::Status full;
  for (int i = 0; i < 500 && full.ok(); ++i, ++n) {  // pages free in the WAL go first
    uint64_t id = 0;
    full = Submit(*stub, n, &id);
    if (full.ok()) accepted.push_back(id);
  }
  ASSERT_FALSE(full.ok()) << "Submit never failed on a full disk";
  EXPECT_NE(Lower(full.error_message()).find("full"), std::string::npos) << full.error_message();
  std::printf("full disk: Submit -> %d %s\n", full.error_code(), full.error_message().c_str());
  // Reads go on; nothing half-stored.
  EXPECT_TRUE(Serving(cell.mission->address()));
  EXPECT_EQ(ListIds(*stub), accepted);
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::GetMissionRequest g;
    g.set_id(accepted.front());
    v1::Mission m;
    EXPECT_TRUE(stub->Get(&ctx, g, &m).ok());
    EXPECT_EQ(m.tasks_size(), 20);
  }
  // Space again: missions are taken again.
  disk.Free();
  uint64_t id = 0;
  const grpc::Status again = Submit(*stub, n++, &id);
  ASSERT_TRUE(again.ok()) << again.error_message() << cell.Logs();
  accepted.push_back(id);
  // A restart sees exactly the accepted missions; the file is intact.
  ASSERT_TRUE(cell.mission->Restart()) << cell.Logs();
  auto stub2 = v1::MissionService::NewStub(testing::Channel(cell.mission->address(), "ops"));
  EXPECT_EQ(ListIds(*stub2), accepted);
  EXPECT_EQ(cell.mission->Stop(SIGTERM) & 0x7f, 0);
  util::SpawnOptions o;
  o.out = util::Stream::kFile;
  o.out_path = disk.dir() + "/../integrity.txt";
  auto p = util::Subprocess::Spawn({"/usr/bin/sqlite3", db, "PRAGMA integrity_check;"}, o);
  ASSERT_TRUE(p.ok()) << p.status();
  p->Wait();
  auto integrity = util::ReadTextFile(o.out_path);
  ASSERT_TRUE(integrity.ok());
  EXPECT_EQ(*integrity, "ok\n");
}

v1::SubmitBuildRequest ScaraRequest() {
  v1::SubmitBuildRequest req;
  auto robot = util::ReadTextFile("robots/abb-irb910sc-2d.yaml");
  EXPECT_TRUE(robot.ok());
  req.set_robot_yaml(*robot);
  auto* g = req.mutable_grid();
  g->mutable_origin_m()->set_x(-0.6);
  g->mutable_origin_m()->set_y(-0.6);
  g->mutable_origin_m()->set_z(-0.2);
  g->set_cell_m(0.05);
  g->set_nx(24);
  g->set_ny(24);
  g->set_nz(8);
  return req;
}

// Submits the build and follows it to its end. A refused submission (the job's own files do
// not fit) comes back as a FAILED progress with the refusal as its error.
v1::JobProgress Build(v1::LutJobService::Stub& stub, bool* refused = nullptr) {
  v1::SubmitBuildResponse resp;
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(30));
    const grpc::Status st = stub.SubmitBuild(&ctx, ScaraRequest(), &resp);
    if (refused) *refused = !st.ok();
    if (!st.ok()) {
      EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
      v1::JobProgress p;
      p.set_state(v1::JobProgress::STATE_FAILED);
      p.set_error(st.error_message());
      return p;
    }
  }
  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::minutes(2));
  v1::WatchJobRequest w;
  w.set_job_id(resp.job_id());
  auto reader = stub.WatchJob(&ctx, w);
  v1::JobProgress p, last;
  while (reader->Read(&p)) last = p;
  reader->Finish();
  return last;
}

// Every LUT in the cache passes its checksums; no temporary is left.
void ExpectCacheClean(const std::string& cache, int* luts = nullptr) {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(cache)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.find(".tmp."), std::string::npos) << "left over: " << e.path();
    if (e.path().extension() == ".lut") {
      ++n;
      EXPECT_TRUE(lut::LutFile::Open(e.path().string()).ok()) << "corrupt: " << e.path();
    }
  }
  if (luts) *luts = n;
}

TEST(FullDisk, LutCache) {
  SmallDisk disk("full_disk_lut", "1m");
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (not root?): test skipped";
  const std::string cache = disk.dir() + "/cache";
  fs::create_directories(cache);
  testing::ServiceProcess job(ILOT_BIN_DIR "/lut-job", {"--cache", cache});
  ASSERT_TRUE(job.Start()) << job.log();
  auto stub = v1::LutJobService::NewStub(testing::Channel(job.address(), "ops"));
  // 1. Not a byte free: the job's own files do not fit.
  disk.Fill();
  bool refused = false;
  v1::JobProgress failed = Build(*stub, &refused);
  EXPECT_EQ(failed.state(), v1::JobProgress::STATE_FAILED) << failed.DebugString();
  EXPECT_NE(Lower(failed.error()).find("no space left"), std::string::npos) << failed.error();
  std::printf("full disk: LUT build %s: %s\n", refused ? "refused" : "failed",
              failed.error().c_str());
  ExpectCacheClean(cache);
  // 2. Room for the job's files but not for the LUT (written last).
  disk.Free();
  {
    std::ofstream out(disk.dir() + "/filler", std::ios::binary);
    const uint64_t keep = 24 * 1024;
    const uint64_t fill = disk.free_bytes() > keep ? disk.free_bytes() - keep : 0;
    const std::string block(4096, 'f');
    for (uint64_t w = 0; w + block.size() <= fill; w += block.size()) out.write(block.data(), 4096);
  }
  failed = Build(*stub, &refused);
  EXPECT_EQ(failed.state(), v1::JobProgress::STATE_FAILED) << failed.DebugString();
  // The failing step is named; the cause ("No space left on device") is there unless the shard
  // worker's own log, on the same full disk, could not be written either (then only its exit).
  EXPECT_FALSE(failed.error().empty());
  std::printf("full disk (24 KiB free): LUT build %s: %s\n", refused ? "refused" : "failed",
              failed.error().c_str());
  ExpectCacheClean(cache);
  // The service goes on serving.
  EXPECT_TRUE(Serving(job.address()));
  {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, seconds(5));
    v1::ListLutsResponse list;
    EXPECT_TRUE(stub->ListLuts(&ctx, {}, &list).ok());
    EXPECT_EQ(list.luts_size(), 0);
  }
  // 3. Space again: the same build succeeds.
  disk.Free();
  const v1::JobProgress done = Build(*stub);
  ASSERT_EQ(done.state(), v1::JobProgress::STATE_DONE) << done.DebugString() << job.log();
  int luts = 0;
  ExpectCacheClean(cache, &luts);
  EXPECT_EQ(luts, 1);
}

}  // namespace
}  // namespace ilot
