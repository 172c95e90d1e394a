// cspace as a real process: deltas in, run-length C-space out (checked against the LUT itself),
// subscribers see the same state, bad deltas are refused and change nothing, parts switch.
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>
#include <set>

#include "ilot/cspace/cspace_runs.h"
#include "ilot/lut/lut_file.h"
#include "ilot/rpc/client.h"
#include "ilot/rpc/grid_convert.h"
#include "ilot/v1/cspace.grpc.pb.h"
#include "service_process.h"

namespace ilot {
namespace {

namespace fs = std::filesystem;

struct Luts {
  std::string robot, tool;
  grid::WorkspaceGrid grid{{-0.6, -0.6, -0.2}, 0.05, {24, 24, 8}};
};

Luts BuildLuts() {
  Luts l;
  const auto dir = fs::temp_directory_path() / ("ilot_cspace_itest_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto robot = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  auto tool = robot::Part::Load("robots/tools/press-part.yaml");
  EXPECT_TRUE(robot.ok() && tool.ok());
  EXPECT_TRUE(robot->Attach(*tool).ok());
  lut::BuildOptions o;
  o.grid = l.grid;
  o.bodies = {true, false};
  l.robot = (dir / "robot.lut").string();
  EXPECT_TRUE(lut::BuildLut(*robot, o, l.robot).ok());
  o.bodies = {false, true};
  l.tool = (dir / "tool.lut").string();
  EXPECT_TRUE(lut::BuildLut(*robot, o, l.tool).ok());
  return l;
}

// The C-cells of one run-length grid of `u`, through the codec the planning service decodes with
// (it refuses malformed runs, so this also checks the encoding is well formed).
std::set<uint32_t> Expand(const v1::CSpaceUpdate& u,
                          const google::protobuf::RepeatedField<uint32_t>& runs) {
  uint64_t n = 1;
  for (uint32_t d : u.dims()) n *= d;
  std::vector<uint8_t> grid(n);
  const absl::Status st = cspace::DecodeRuns({runs.data(), static_cast<size_t>(runs.size())}, grid);
  EXPECT_TRUE(st.ok()) << st;
  std::set<uint32_t> s;
  for (size_t c = 0; c < grid.size(); ++c) {
    if (grid[c] != 0) s.insert(static_cast<uint32_t>(c));
  }
  return s;
}

std::set<uint32_t> Union(const std::vector<std::string>& luts, const std::vector<uint32_t>& cells) {
  std::set<uint32_t> s;
  for (const auto& p : luts) {
    auto f = lut::LutFile::Open(p);
    EXPECT_TRUE(f.ok());
    for (uint32_t c : cells) {
      f->ForEachRun(c, [&](uint32_t a, uint32_t n) {
        for (uint32_t i = a; i < a + n; ++i) s.insert(i);
      });
    }
  }
  return s;
}

TEST(CSpace, ProjectsSubscribesRejectsAndSwitchesParts) {
  const Luts luts = BuildLuts();
  testing::ServiceProcess svc(ILOT_BIN_DIR "/cspace",
                              {"--lut", luts.robot, "--part", "preform=" + luts.tool});
  ASSERT_TRUE(svc.Start()) << svc.log();
  auto channel = testing::Channel(svc.address());
  auto stub = v1::CSpaceService::NewStub(channel);

  grpc::ClientContext sub_ctx;
  rpc::SetDeadline(sub_ctx, std::chrono::seconds(120));
  auto sub = stub->Subscribe(&sub_ctx, {});
  v1::CSpaceUpdate initial;
  ASSERT_TRUE(sub->Read(&initial));
  EXPECT_EQ(initial.obstacle_runs_size(), 0);

  grpc::ClientContext ctx;
  rpc::SetDeadline(ctx, std::chrono::seconds(120));
  auto stream = stub->Project(&ctx);
  // Obstacles near the robot, one human cell.
  std::vector<uint32_t> obstacles = {static_cast<uint32_t>(luts.grid.Flat(15, 12, 4)),
                                     static_cast<uint32_t>(luts.grid.Flat(8, 14, 4))};
  const uint32_t human = static_cast<uint32_t>(luts.grid.Flat(12, 17, 4));
  v1::GridDelta d;
  d.mutable_header()->set_sequence(1);
  d.mutable_header()->set_source_time_unix_ns(123456789);
  for (uint32_t c : obstacles) {
    d.add_cells(c);
    d.mutable_labels()->push_back(static_cast<char>(v1::CELL_LABEL_OBSTACLE));
  }
  d.add_cells(human);
  d.mutable_labels()->push_back(static_cast<char>(v1::CELL_LABEL_HUMAN));
  ASSERT_TRUE(stream->Write(d));
  v1::CSpaceUpdate u;
  ASSERT_TRUE(stream->Read(&u));
  EXPECT_EQ(u.source().sequence(), 1u);
  EXPECT_EQ(u.header().source_time_unix_ns(), 123456789);
  const auto want_obs = Union({luts.robot}, obstacles);
  const auto want_hum = Union({luts.robot}, {human});
  ASSERT_FALSE(want_obs.empty());
  EXPECT_EQ(Expand(u, u.obstacle_runs()), want_obs);
  EXPECT_EQ(Expand(u, u.human_runs()), want_hum);
  EXPECT_GT(u.changed_ccells(), 0u);
  // The subscriber sees the same state.
  v1::CSpaceUpdate seen;
  ASSERT_TRUE(sub->Read(&seen));
  EXPECT_EQ(Expand(seen, seen.obstacle_runs()), want_obs);

  // Picking up the preform: its LUT part now counts for the occupied cells.
  {
    grpc::ClientContext pctx;
    rpc::SetDeadline(pctx, std::chrono::seconds(10));
    v1::SetPartRequest req;
    req.set_part("preform");
    req.set_enabled(true);
    v1::SetPartResponse resp;
    ASSERT_TRUE(stub->SetPart(&pctx, req, &resp).ok());
    ASSERT_EQ(resp.enabled_parts_size(), 1);
    v1::CSpaceUpdate with_part;
    ASSERT_TRUE(sub->Read(&with_part));
    EXPECT_EQ(Expand(with_part, with_part.obstacle_runs()),
              Union({luts.robot, luts.tool}, obstacles));
  }

  // Freeing a cell removes exactly its C-obstacle.
  v1::GridDelta freed;
  freed.mutable_header()->set_sequence(2);
  freed.add_cells(obstacles[1]);
  freed.mutable_labels()->push_back(static_cast<char>(v1::CELL_LABEL_FREE));
  ASSERT_TRUE(stream->Write(freed));
  ASSERT_TRUE(stream->Read(&u));
  EXPECT_EQ(Expand(u, u.obstacle_runs()), Union({luts.robot, luts.tool}, {obstacles[0]}));

  // A malformed delta ends the stream with INVALID_ARGUMENT and changes nothing.
  v1::GridDelta bad;
  bad.mutable_header()->set_sequence(3);
  bad.add_cells(static_cast<uint32_t>(luts.grid.Cells()) + 5);
  bad.mutable_labels()->push_back(static_cast<char>(v1::CELL_LABEL_OBSTACLE));
  stream->Write(bad);
  stream->WritesDone();
  while (stream->Read(&u)) {
  }
  const auto st = stream->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  grpc::ClientContext ictx;
  rpc::SetDeadline(ictx, std::chrono::seconds(10));
  v1::CSpaceInfo info;
  ASSERT_TRUE(stub->GetInfo(&ictx, {}, &info).ok());
  EXPECT_EQ(info.updates(), 4u);  // initial snapshot, two deltas, one part switch
  EXPECT_EQ(info.robot(), "abb-irb910sc-2d");
  sub_ctx.TryCancel();
  EXPECT_EQ(svc.Stop(SIGTERM), 0);
}

// A delta whose grid is not the LUT's grid (origin, cell, dims; NaN included) ends the stream
// with INVALID_ARGUMENT naming the field and changes nothing; the LUT's own grid is accepted.
TEST(CSpace, RefusesADeltaOnAnotherGrid) {
  const Luts luts = BuildLuts();
  testing::ServiceProcess svc(ILOT_BIN_DIR "/cspace", {"--lut", luts.robot});
  ASSERT_TRUE(svc.Start()) << svc.log();
  auto stub = v1::CSpaceService::NewStub(testing::Channel(svc.address()));
  const uint32_t cell = static_cast<uint32_t>(luts.grid.Flat(15, 12, 4));
  auto delta = [&](auto edit) {
    v1::GridDelta d;
    d.mutable_header()->set_sequence(1);
    rpc::ToProto(luts.grid, d.mutable_grid());
    d.add_cells(cell);
    d.mutable_labels()->push_back(static_cast<char>(v1::CELL_LABEL_OBSTACLE));
    edit(*d.mutable_grid());
    return d;
  };
  auto project = [&](const v1::GridDelta& d, v1::CSpaceUpdate* u) {
    grpc::ClientContext ctx;
    rpc::SetDeadline(ctx, std::chrono::seconds(30));
    auto stream = stub->Project(&ctx);
    stream->Write(d);
    stream->WritesDone();
    bool got = false;
    while (stream->Read(u)) got = true;
    const grpc::Status st = stream->Finish();
    EXPECT_EQ(got, st.ok());
    return st;
  };
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<std::string, v1::GridDelta>> bad = {
      {"origin_m.x", delta([](v1::WorkspaceGrid& g) {
         g.mutable_origin_m()->set_x(99);
         g.mutable_origin_m()->set_y(99);
         g.mutable_origin_m()->set_z(99);
       })},
      {"origin_m.z", delta([](v1::WorkspaceGrid& g) { g.mutable_origin_m()->set_z(nan); })},
      {"cell_m", delta([](v1::WorkspaceGrid& g) { g.set_cell_m(nan); })},
      {"cell_m", delta([](v1::WorkspaceGrid& g) { g.set_cell_m(0.05 + 1e-6); })},
      {"ny", delta([](v1::WorkspaceGrid& g) { g.set_ny(g.ny() + 1); })},
  };
  v1::CSpaceUpdate u;
  for (const auto& [field, d] : bad) {
    const grpc::Status st = project(d, &u);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << field;
    EXPECT_NE(st.error_message().find("grid." + field), std::string::npos) << st.error_message();
  }
  grpc::ClientContext ictx;
  rpc::SetDeadline(ictx, std::chrono::seconds(10));
  v1::CSpaceInfo info;
  ASSERT_TRUE(stub->GetInfo(&ictx, {}, &info).ok());
  EXPECT_EQ(info.updates(), 0u);  // nothing applied
  // The LUT's own grid passes.
  const grpc::Status ok = project(delta([](v1::WorkspaceGrid&) {}), &u);
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(Expand(u, u.obstacle_runs()), Union({luts.robot}, {cell}));
  EXPECT_EQ(svc.Stop(SIGTERM), 0);
}

}  // namespace
}  // namespace ilot
