// ilot_lut_builds_total{result}: what a scrape of lut-job's registry shows after a build that
// fails (a shard worker exits 3), one that is cancelled and one that is done (the real ilotctl),
// each counted once under its own result; a cache hit is no build.
#include "build_metrics.h"

#include <gtest/gtest.h>
#include <prometheus/text_serializer.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace ilot::lutjob {
namespace {

namespace fs = std::filesystem;

std::string CacheDir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("ilot_buildmetrics_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

BuildRequest ScaraRequest(double x0) {
  BuildRequest r;
  std::ifstream robot("robots/abb-irb910sc-2d.yaml");
  r.robot_yaml.assign(std::istreambuf_iterator<char>(robot), {});
  grid::WorkspaceGrid g;
  g.origin_0 = Eigen::Vector3d(x0, -0.6, -0.2);
  g.cell_m = 0.1;
  g.dims = {12, 12, 4};
  r.grid = g;
  return r;
}

JobSnapshot WaitEnded(const JobManager& dut, const std::string& id) {
  uint64_t seen = 0;
  for (;;) {
    auto s = dut.WaitChange(id, seen, std::chrono::seconds(1));
    EXPECT_TRUE(s.ok()) << s.status();
    if (!s.ok()) return {};
    if (s->state == JobState::kDone || s->state == JobState::kFailed) return *s;
    seen = s->version;
  }
}

// ilot_lut_builds_total's samples in the registry's text exposition, as "result=value" lines in
// result order (a family's series come out in no fixed order).
std::string Scrape(prometheus::Registry& registry) {
  const std::string text = prometheus::TextSerializer().Serialize(registry.Collect());
  const std::string prefix = "ilot_lut_builds_total{result=\"";
  std::map<std::string, std::string> by_result;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(prefix, 0) != 0) continue;
    const size_t end = line.find("\"}", prefix.size());
    if (end == std::string::npos) continue;
    by_result[line.substr(prefix.size(), end - prefix.size())] = line.substr(end + 3);
  }
  std::string out;
  for (const auto& [result, value] : by_result) out += result + "=" + value + "\n";
  return out;
}

std::unique_ptr<JobManager> Manager(const std::string& cache, std::vector<std::string> worker,
                                    BuildMetrics& metrics) {
  JobManagerOptions o;
  o.cache_dir = cache;
  o.worker = std::move(worker);
  o.on_build_end = metrics.Callback();
  auto m = JobManager::Create(std::move(o));
  EXPECT_TRUE(m.ok()) << m.status();
  return m.ok() ? std::move(*m) : nullptr;
}

TEST(BuildMetrics, EverySeriesIsExportedAtZeroBeforeAnyBuild) {
  prometheus::Registry registry;
  BuildMetrics metrics(registry);
  EXPECT_EQ(Scrape(registry), "cancelled=0\ndone=0\nfailed=0\n");
}

TEST(BuildMetrics, AFailedBuildIncrementsFailedOnly) {
  prometheus::Registry registry;
  BuildMetrics metrics(registry);
  auto dut =
      Manager(CacheDir("fail"), {"/bin/sh", "-c", "echo boom >&2; exit 3", "fake-worker"}, metrics);
  ASSERT_NE(dut, nullptr);
  auto sub = dut->Submit(ScaraRequest(-0.6));
  ASSERT_TRUE(sub.ok()) << sub.status();
  const JobSnapshot end = WaitEnded(*dut, sub->job_id);
  ASSERT_EQ(end.state, JobState::kFailed);
  EXPECT_NE(end.error.find("boom"), std::string::npos) << end.error;
  EXPECT_EQ(Scrape(registry), "cancelled=0\ndone=0\nfailed=1\n");
}

TEST(BuildMetrics, ACancelledBuildIsNotAFailure) {
  prometheus::Registry registry;
  BuildMetrics metrics(registry);
  auto dut =
      Manager(CacheDir("cancel"),
              {"/bin/sh", "-c", "echo progress 1 100; exec /bin/sleep 60", "fake-worker"}, metrics);
  ASSERT_NE(dut, nullptr);
  auto sub = dut->Submit(ScaraRequest(-0.6));
  ASSERT_TRUE(sub.ok()) << sub.status();
  ASSERT_TRUE(dut->Cancel(sub->job_id).ok());
  EXPECT_EQ(WaitEnded(*dut, sub->job_id).error, "cancelled");
  EXPECT_EQ(Scrape(registry), "cancelled=1\ndone=0\nfailed=0\n");
}

TEST(BuildMetrics, ADoneBuildIsCountedOnceAndACacheHitNotAtAll) {
  prometheus::Registry registry;
  BuildMetrics metrics(registry);
  auto dut = Manager(CacheDir("done"), {std::string(ILOT_BIN_DIR) + "/ilotctl"}, metrics);
  ASSERT_NE(dut, nullptr);
  auto sub = dut->Submit(ScaraRequest(-0.6));
  ASSERT_TRUE(sub.ok()) << sub.status();
  ASSERT_EQ(WaitEnded(*dut, sub->job_id).state, JobState::kDone);
  auto hit = dut->Submit(ScaraRequest(-0.6));
  ASSERT_TRUE(hit.ok() && hit->cached);
  EXPECT_EQ(Scrape(registry), "cancelled=0\ndone=1\nfailed=0\n");
}

}  // namespace
}  // namespace ilot::lutjob
