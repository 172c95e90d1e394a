// CSpaceProjection against a brute-force recount, on a real (small) SCARA LUT built here.
#include "ilot/cspace/cspace_projection.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <limits>
#include <random>

#include "ilot/lut/lut_file.h"

namespace ilot::cspace {
namespace {

namespace fs = std::filesystem;

std::string Dir() {
  static const std::string d = [] {
    auto p = fs::temp_directory_path() / ("ilot_cspace_test_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p.string();
  }();
  return d;
}

grid::WorkspaceGrid SmallGrid() { return {{-0.6, -0.6, -0.4}, 0.05, {24, 24, 12}}; }

robot::RobotModel ScaraWithTool() {
  auto m = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  EXPECT_TRUE(m.ok()) << m.status();
  auto tool = robot::Part::Load("robots/tools/suction-gripper.yaml");
  EXPECT_TRUE(tool.ok()) << tool.status();
  EXPECT_TRUE(m->Attach(*tool).ok());
  return *std::move(m);
}

/// The robot LUT (bodies robot) and the tool LUT (bodies parts), built once per process.
struct Luts {
  std::string robot, part;
};
const Luts& BuiltLuts() {
  static const Luts luts = [] {
    Luts l{Dir() + "/robot.lut", Dir() + "/part.lut"};
    const auto robot = ScaraWithTool();
    lut::BuildOptions o;
    o.grid = SmallGrid();
    o.bodies = {.robot = true, .parts = false};
    EXPECT_TRUE(lut::BuildLut(robot, o, l.robot).ok());
    o.bodies = {.robot = false, .parts = true};
    EXPECT_TRUE(lut::BuildLut(robot, o, l.part).ok());
    return l;
  }();
  return luts;
}

std::shared_ptr<RunSource> Open(const std::string& path) {
  auto s = RunSource::Open(path);
  EXPECT_TRUE(s.ok()) << s.status();
  return std::make_shared<RunSource>(*std::move(s));
}

constexpr uint32_t kRefused = std::numeric_limits<uint32_t>::max();  // never a real count

std::vector<lut::Run> RunsOf(RunSource& s, int64_t cell) {
  auto runs = s.Runs(cell);
  EXPECT_TRUE(runs.ok()) << runs.status();
  return runs.ok() ? *std::move(runs) : std::vector<lut::Run>{};
}

/// Brute force: counters recomputed from the labels, the LUT runs and the enabled sources.
struct Reference {
  std::vector<uint32_t> obstacle, human;
};
Reference Recount(std::span<const uint8_t> labels,
                  const std::vector<std::shared_ptr<RunSource>>& srcs, uint64_t ccells) {
  Reference r{std::vector<uint32_t>(ccells, 0), std::vector<uint32_t>(ccells, 0)};
  for (size_t c = 0; c < labels.size(); ++c) {
    if (labels[c] == 0) continue;
    auto& dst = labels[c] == 2 ? r.human : r.obstacle;
    for (const auto& s : srcs) {
      for (const lut::Run& run : RunsOf(*s, static_cast<int64_t>(c))) {
        for (uint32_t i = 0; i < run.length; ++i) ++dst[run.start + i];
      }
    }
  }
  return r;
}

void ExpectMatches(const CSpaceProjection& dut, const Reference& ref) {
  int64_t obstacle_cells = 0;
  for (uint32_t c = 0; c < dut.CSpaceCells(); ++c) {
    ASSERT_EQ(dut.ObstacleCount(c).value_or(kRefused), ref.obstacle[c]) << "C-cell " << c;
    ASSERT_EQ(dut.HumanCount(c).value_or(kRefused), ref.human[c]) << "C-cell " << c;
    ASSERT_EQ(dut.obstacle()[c], ref.obstacle[c] > 0 ? 1 : 0) << "C-cell " << c;
    ASSERT_EQ(dut.human()[c], ref.human[c] > 0 ? 1 : 0) << "C-cell " << c;
    obstacle_cells += dut.obstacle()[c];
  }
  EXPECT_GT(obstacle_cells, 0);
}

std::vector<LabelledCell> RandomCells(std::mt19937& rng, int64_t wcells, int n) {
  std::uniform_int_distribution<int64_t> cell(0, wcells - 1);
  std::uniform_int_distribution<int> label(0, 2);
  std::vector<LabelledCell> out;
  for (int i = 0; i < n; ++i) out.push_back({cell(rng), static_cast<Label>(label(rng))});
  return out;
}

TEST(CSpaceProjection, LutSourceRunsEqualProjector) {
  auto file = Open(BuiltLuts().robot);
  auto proj =
      RunSource::FromProjector(ScaraWithTool(), SmallGrid(), {.robot = true, .parts = false});
  EXPECT_STREQ(file->kind(), "file");
  EXPECT_STREQ(proj.kind(), "projector");
  EXPECT_EQ(file->cspace_dims(), proj.cspace_dims());
  int nonempty = 0;
  for (int64_t c = 0; c < SmallGrid().Cells(); c += 7) {
    const auto want = RunsOf(*file, c);
    ASSERT_EQ(RunsOf(proj, c), want) << "cell " << c;
    ASSERT_EQ(RunsOf(proj, c), want) << "cell " << c << " (memoised)";
    nonempty += want.empty() ? 0 : 1;
  }
  EXPECT_GT(nonempty, 50);
}

TEST(CSpaceProjection, IncrementalEqualsRebuildAfterRandomDeltas) {
  auto robot = Open(BuiltLuts().robot);
  auto dut = CSpaceProjection::Create(robot);
  ASSERT_TRUE(dut.ok()) << dut.status();
  const int64_t wcells = SmallGrid().Cells();
  std::mt19937 rng(20240611);
  ASSERT_TRUE(dut->Rebuild(RandomCells(rng, wcells, 300)).ok());
  std::vector<uint8_t> prev_obs(dut->CSpaceCells(), 0), prev_hum(dut->CSpaceCells(), 0);
  {
    auto changed = dut->Publish();
    EXPECT_FALSE(changed.empty());
    for (uint32_t c : changed) {
      prev_obs[c] = dut->obstacle()[c];
      prev_hum[c] = dut->human()[c];
    }
  }
  std::uniform_int_distribution<int> batch(1, 40);
  for (int step = 0; step < 400; ++step) {
    // Mix single deltas and whole-grid label updates.
    if (step % 50 == 49) {
      std::vector<uint8_t> labels(dut->labels().begin(), dut->labels().end());
      for (const auto& lc : RandomCells(rng, wcells, 60))
        labels[static_cast<size_t>(lc.cell)] = static_cast<uint8_t>(lc.label);
      ASSERT_TRUE(dut->ApplyLabels(labels).ok());
    } else {
      ASSERT_TRUE(dut->Apply(RandomCells(rng, wcells, batch(rng))).ok());
    }
    if (step % 3 != 0) continue;  // publish every few updates: changes accumulate
    auto changed = dut->Publish();
    // The change list is exactly the set of C-cells whose published bits differ.
    std::vector<uint8_t> is_changed(dut->CSpaceCells(), 0);
    for (size_t i = 0; i < changed.size(); ++i) {
      if (i > 0) {
        ASSERT_LT(changed[i - 1], changed[i]);
      }
      is_changed[changed[i]] = 1;
    }
    for (uint32_t c = 0; c < dut->CSpaceCells(); ++c) {
      const bool differs = prev_obs[c] != dut->obstacle()[c] || prev_hum[c] != dut->human()[c];
      ASSERT_EQ(differs, is_changed[c] == 1) << "step " << step << " C-cell " << c;
      prev_obs[c] = dut->obstacle()[c];
      prev_hum[c] = dut->human()[c];
    }
  }
  dut->Publish();
  std::vector<std::shared_ptr<RunSource>> srcs;
  srcs.push_back(robot);
  ExpectMatches(*dut, Recount(dut->labels(), srcs, dut->CSpaceCells()));
  // A fresh projection rebuilt from the final labels is identical.
  auto fresh = CSpaceProjection::Create(robot);
  ASSERT_TRUE(fresh.ok());
  std::vector<LabelledCell> occupied;
  for (size_t c = 0; c < dut->labels().size(); ++c) {
    if (dut->labels()[c] != 0)
      occupied.push_back({static_cast<int64_t>(c), static_cast<Label>(dut->labels()[c])});
  }
  EXPECT_GT(occupied.size(), 100u);
  ASSERT_TRUE(fresh->Rebuild(occupied).ok());
  fresh->Publish();
  EXPECT_TRUE(
      std::equal(fresh->obstacle().begin(), fresh->obstacle().end(), dut->obstacle().begin()));
  EXPECT_TRUE(std::equal(fresh->human().begin(), fresh->human().end(), dut->human().begin()));
  EXPECT_GT(dut->OccupiedCells(Label::kObstacle) + dut->OccupiedCells(Label::kHuman), 0);
}

TEST(CSpaceProjection, PartOnOffEqualsRebuildWithAndWithoutPart) {
  auto robot = Open(BuiltLuts().robot);
  auto part = Open(BuiltLuts().part);
  auto dut = CSpaceProjection::Create(robot);
  ASSERT_TRUE(dut.ok());
  auto id = dut->AddPart(part, false);
  ASSERT_TRUE(id.ok()) << id.status();
  std::mt19937 rng(77);
  const int64_t wcells = SmallGrid().Cells();
  ASSERT_TRUE(dut->Rebuild(RandomCells(rng, wcells, 400)).ok());
  for (int round = 0; round < 6; ++round) {
    const bool on = round % 2 == 0;
    ASSERT_TRUE(dut->SetPartEnabled(*id, on).ok());
    ASSERT_TRUE(dut->Apply(RandomCells(rng, wcells, 30)).ok());
    dut->Publish();
    std::vector<std::shared_ptr<RunSource>> srcs;
    srcs.push_back(robot);
    if (on) srcs.push_back(part);
    ExpectMatches(*dut, Recount(dut->labels(), srcs, dut->CSpaceCells()));
    // A projection created with exactly these sources and rebuilt from the labels agrees.
    auto fresh = CSpaceProjection::Create(robot);
    ASSERT_TRUE(fresh.ok());
    if (on) {
      ASSERT_TRUE(fresh->AddPart(part, true).ok());
    }
    std::vector<LabelledCell> occ;
    for (size_t c = 0; c < dut->labels().size(); ++c) {
      if (dut->labels()[c] != 0)
        occ.push_back({static_cast<int64_t>(c), static_cast<Label>(dut->labels()[c])});
    }
    ASSERT_TRUE(fresh->Rebuild(occ).ok());
    fresh->Publish();
    EXPECT_TRUE(
        std::equal(fresh->obstacle().begin(), fresh->obstacle().end(), dut->obstacle().begin()));
    EXPECT_TRUE(std::equal(fresh->human().begin(), fresh->human().end(), dut->human().begin()));
  }
}

TEST(CSpaceProjection, TheToolAddsCObstacleCells) {
  // The gripper reaches below the quill: a cell under the flange at full stroke is hit by the
  // tool only, so the part LUT marks C-cells the robot LUT does not.
  auto robot = Open(BuiltLuts().robot);
  auto part = Open(BuiltLuts().part);
  int64_t only_part = 0;
  for (int64_t c = 0; c < SmallGrid().Cells(); ++c) {
    if (RunsOf(*robot, c).empty() && !RunsOf(*part, c).empty()) ++only_part;
  }
  EXPECT_GT(only_part, 0);
}

TEST(CSpaceProjection, CountersPastUint16StayExact) {
  // Synthetic table: 70,000 workspace cells all covering C-cells [0, 4).
  const grid::WorkspaceGrid g{{0, 0, 0}, 0.1, {70, 50, 20}};
  std::vector<std::vector<lut::Run>> runs(static_cast<size_t>(g.Cells()), {{0, 4}});
  runs[5] = {{2, 6}};
  auto table = RunSource::FromRuns(g, {4, 2}, runs);
  ASSERT_TRUE(table.ok()) << table.status();
  auto dut = CSpaceProjection::Create(std::make_shared<RunSource>(*std::move(table)));
  ASSERT_TRUE(dut.ok());
  std::vector<LabelledCell> all;
  for (int64_t c = 0; c < g.Cells(); ++c) all.push_back({c, Label::kObstacle});
  ASSERT_TRUE(dut->Rebuild(all).ok());
  dut->Publish();
  EXPECT_EQ(dut->ObstacleCount(0).value_or(kRefused), 69999u);  // cell 5 covers [2, 8) instead
  EXPECT_EQ(dut->ObstacleCount(3).value_or(kRefused), 70000u);
  EXPECT_EQ(dut->ObstacleCount(4).value_or(kRefused), 1u);
  // Free all but 3 cells, one at a time through the overflow and back.
  std::vector<LabelledCell> freed;
  for (int64_t c = 3; c < g.Cells(); ++c) freed.push_back({c, Label::kFree});
  ASSERT_TRUE(dut->Apply(freed).ok());
  auto changed = dut->Publish();
  EXPECT_EQ(dut->ObstacleCount(0).value_or(kRefused), 3u);
  EXPECT_EQ(dut->ObstacleCount(4).value_or(kRefused), 0u);
  EXPECT_EQ(std::vector<uint32_t>(changed.begin(), changed.end()),
            (std::vector<uint32_t>{4, 5, 6, 7}));
  EXPECT_EQ(dut->obstacle()[0], 1);
  EXPECT_EQ(dut->obstacle()[4], 0);
}

TEST(CSpaceProjection, RejectsBadInput) {
  auto robot = Open(BuiltLuts().robot);
  auto dut = CSpaceProjection::Create(robot);
  ASSERT_TRUE(dut.ok());
  const std::vector<LabelledCell> bad{{SmallGrid().Cells(), Label::kObstacle}};
  EXPECT_EQ(dut->Apply(bad).code(), absl::StatusCode::kInvalidArgument);
  const std::vector<LabelledCell> bad_label{{0, static_cast<Label>(7)}};
  EXPECT_EQ(dut->Rebuild(bad_label).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(dut->ApplyLabels(std::vector<uint8_t>(3, 0)).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(dut->SetPartEnabled(1, true).code(), absl::StatusCode::kInvalidArgument);
  // A part with another grid is refused.
  const grid::WorkspaceGrid other{{0, 0, 0}, 0.1, {2, 2, 2}};
  auto table =
      RunSource::FromRuns(other, robot->cspace_dims(), std::vector<std::vector<lut::Run>>(8));
  ASSERT_TRUE(table.ok());
  EXPECT_EQ(dut->AddPart(std::make_shared<RunSource>(*std::move(table)), true).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(CSpaceProjection::Create(nullptr).ok());
}

TEST(CSpaceProjection, OutOfRangeCellsAreRefusedNotRead) {
  const grid::WorkspaceGrid g{{0, 0, 0}, 0.1, {2, 2, 2}};
  std::vector<std::vector<lut::Run>> runs(static_cast<size_t>(g.Cells()), {{1, 2}});
  auto table = RunSource::FromRuns(g, {4, 2}, runs);
  ASSERT_TRUE(table.ok()) << table.status();
  int calls = 0;
  for (const int64_t cell : {int64_t{-1}, g.Cells(), int64_t{1} << 40}) {
    const absl::Status st = table->ForEachRun(cell, [&](uint32_t, uint32_t) { ++calls; });
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << cell;
    EXPECT_EQ(table->Runs(cell).status().code(), absl::StatusCode::kInvalidArgument) << cell;
  }
  EXPECT_EQ(calls, 0);
  EXPECT_TRUE(table->ForEachRun(g.Cells() - 1, [&](uint32_t, uint32_t) { ++calls; }).ok());
  EXPECT_EQ(calls, 1);

  auto dut = CSpaceProjection::Create(std::make_shared<RunSource>(*std::move(table)));
  ASSERT_TRUE(dut.ok());
  const auto last = static_cast<uint32_t>(dut->CSpaceCells() - 1);
  EXPECT_TRUE(dut->ObstacleCount(last).ok());
  EXPECT_EQ(dut->ObstacleCount(last + 1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(dut->HumanCount(last + 1).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ilot::cspace

namespace ilot::cspace {
namespace {

// A keep-out zone (human_only) is an obstacle whatever the updates say: the counters equal a
// recount in which its free cells are obstacles and its human cells stay human.
TEST(CSpaceProjection, KeepOutCellsCountAsObstaclesUnlessHuman) {
  auto src = Open(BuiltLuts().robot);
  auto dut = CSpaceProjection::Create(src);
  ASSERT_TRUE(dut.ok()) << dut.status();
  const grid::WorkspaceGrid g = SmallGrid();
  std::vector<uint32_t> keep_out;
  for (int k = 0; k < g.dims[2]; ++k) {
    for (int j = 0; j < 4; ++j) {
      for (int i = 0; i < 4; ++i)
        keep_out.push_back(static_cast<uint32_t>(g.Flat(18 + i, 18 + j, k)));
    }
  }
  ASSERT_TRUE(dut->SetKeepOut(keep_out).ok());
  std::mt19937 rng(11);
  for (int round = 0; round < 4; ++round) {
    ASSERT_TRUE(dut->Apply(RandomCells(rng, g.Cells(), 300)).ok());
    // Free some keep-out cells and put a human in one: the first stay obstacles.
    std::vector<LabelledCell> d{{keep_out[0], Label::kFree}, {keep_out[1], Label::kHuman}};
    ASSERT_TRUE(dut->Apply(d).ok());
    dut->Publish();
    std::vector<uint8_t> expected(dut->labels().begin(), dut->labels().end());
    for (uint32_t c : keep_out) {
      ASSERT_NE(expected[c], static_cast<uint8_t>(Label::kFree)) << c;
    }
    EXPECT_EQ(expected[keep_out[0]], static_cast<uint8_t>(Label::kObstacle));
    EXPECT_EQ(expected[keep_out[1]], static_cast<uint8_t>(Label::kHuman));
    ExpectMatches(*dut, Recount(expected, {src}, dut->CSpaceCells()));
  }
  const uint32_t outside[] = {static_cast<uint32_t>(g.Cells())};
  EXPECT_FALSE(dut->SetKeepOut(outside).ok());
}

}  // namespace
}  // namespace ilot::cspace
