#include "ilot/lut/lut_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "ilot/util/hash.h"
#include "ilot/util/mapped_file.h"

namespace ilot::lut {
namespace {

namespace fs = std::filesystem;

std::string Dir() {
  static const std::string d = [] {
    auto p = fs::temp_directory_path() / ("ilot_lut_test_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p.string();
  }();
  return d;
}

robot::RobotModel Scara() {
  auto m = robot::RobotModel::Load("robots/abb-irb910sc-2d.yaml");
  EXPECT_TRUE(m.ok()) << m.status();
  return *std::move(m);
}

grid::WorkspaceGrid SmallGrid() { return {{-0.6, -0.6, -0.2}, 0.05, {24, 24, 8}}; }

std::string ReadAll(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void WriteAll(const std::string& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

std::string Build(const std::string& name, int threads, int shard = 0, int shards = 1) {
  const std::string path = Dir() + "/" + name;
  BuildOptions o;
  o.grid = SmallGrid();
  o.threads = threads;
  o.shard_index = shard;
  o.shard_count = shards;
  auto st = BuildLut(Scara(), o, path);
  EXPECT_TRUE(st.ok()) << st.status();
  return path;
}

TEST(LutFile, RoundTripEqualsProjector) {
  const std::string path = Build("a.lut", 2);
  auto dut = LutFile::Open(path);
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_TRUE(dut->complete());
  const auto robot = Scara();
  const CellProjector proj(robot, SmallGrid(), {});
  uint64_t runs_total = 0, nonempty = 0;
  for (int64_t c = 0; c < SmallGrid().Cells(); ++c) {
    std::vector<lut::Run> want;
    proj.Project(c, want);
    ASSERT_EQ(dut->Runs(static_cast<uint64_t>(c)), want) << "cell " << c;
    runs_total += want.size();
    nonempty += want.empty() ? 0 : 1;
  }
  EXPECT_EQ(dut->header().total_runs, runs_total);
  EXPECT_EQ(dut->header().nonempty_cells, nonempty);
  EXPECT_GT(nonempty, 100u);
  EXPECT_EQ(dut->content_hash_hex(), ContentHashHex(robot, SmallGrid(), {}));
  EXPECT_EQ(dut->cspace_dims(), robot.CSpaceDims());
}

TEST(LutFile, ThreadsAndShardsGiveTheSameBytes) {
  const std::string one = ReadAll(Build("t1.lut", 1));
  EXPECT_EQ(one, ReadAll(Build("t2.lut", 2)));
  std::vector<std::string> shards;
  for (int i = 2; i >= 0; --i) shards.push_back(Build("s" + std::to_string(i) + ".lut", 1, i, 3));
  const std::string merged = Dir() + "/merged.lut";
  ASSERT_TRUE(MergeLutShards(shards, merged).ok());
  EXPECT_EQ(one, ReadAll(merged));
  // A missing shard is refused.
  const auto st = MergeLutShards({shards[0], shards[2]}, Dir() + "/bad.lut");
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition) << st;
  EXPECT_FALSE(fs::exists(Dir() + "/bad.lut"));
}

TEST(LutFile, CorruptTruncatedAndMismatchedFilesAreRejected) {
  const std::string good = ReadAll(Build("good.lut", 2));
  const std::string p = Dir() + "/bad.lut";
  auto expect_error = [&](const std::string& bytes, absl::StatusCode code,
                          const std::string& what) {
    WriteAll(p, bytes);
    auto f = LutFile::Open(p);
    ASSERT_FALSE(f.ok()) << what;
    EXPECT_EQ(f.status().code(), code) << what << ": " << f.status();
    EXPECT_NE(f.status().message().find(what), std::string::npos) << f.status();
  };
  expect_error(good.substr(0, good.size() - 100), absl::StatusCode::kDataLoss, "truncated");
  expect_error(good.substr(0, 100), absl::StatusCode::kDataLoss, "truncated");
  expect_error(good + "x", absl::StatusCode::kDataLoss, "trailing bytes");
  std::string body = good;
  body[600] = static_cast<char>(body[600] ^ 0x10);
  expect_error(body, absl::StatusCode::kDataLoss, "body checksum");
  std::string header = good;
  header[60] = static_cast<char>(header[60] ^ 0x01);
  expect_error(header, absl::StatusCode::kDataLoss, "header checksum");
  std::string magic = good;
  magic[0] = 'X';
  expect_error(magic, absl::StatusCode::kDataLoss, "magic");
  expect_error("", absl::StatusCode::kInvalidArgument, "empty");
  // A valid LUT for other inputs.
  WriteAll(p, good);
  auto other = Scara();
  auto tool = robot::Part::Load("robots/tools/suction-gripper.yaml");
  ASSERT_TRUE(tool.ok());
  ASSERT_TRUE(other.Attach(*tool).ok());
  auto f = LutFile::Open(p, ContentHash(other, SmallGrid(), {}));
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(LutFile::Open(p, ContentHash(Scara(), SmallGrid(), {})).ok());
}

// Found by tests/fuzz/lut_file_fuzz (mode 1: checksums made correct): a hostile file with valid
// checksums passed Open with a header, index or runs that made readers (lut info, cspace) read
// outside the file or yield C-cells outside the C-space. Each is now a DataLoss naming it.
TEST(LutFile, HostileFilesWithCorrectChecksumsAreRejected) {
  const std::string good = ReadAll(Build("hostile.lut", 1));
  const std::string p = Dir() + "/hostile-bad.lut";
  auto header = [&](const std::string& bytes) {
    FileHeader h;
    std::memcpy(&h, bytes.data(), sizeof h);
    return h;
  };
  // Writes `bytes` with header h, both checksums recomputed, and expects Open to name `what`.
  auto expect_error = [&](FileHeader h, std::string bytes, const std::string& what) {
    h.body_checksum = util::Checksum64(bytes.data() + sizeof h, bytes.size() - sizeof h);
    h.header_checksum = util::Checksum64(&h, offsetof(FileHeader, header_checksum));
    std::memcpy(bytes.data(), &h, sizeof h);
    WriteAll(p, bytes);
    auto f = LutFile::Open(p);
    ASSERT_FALSE(f.ok()) << what;
    EXPECT_EQ(f.status().code(), absl::StatusCode::kDataLoss) << f.status();
    EXPECT_NE(f.status().message().find(what), std::string::npos) << f.status();
  };
  const FileHeader h0 = header(good);
  // Resealing the good file unchanged passes (the helper itself is right).
  {
    FileHeader h = h0;
    std::string bytes = good;
    h.header_checksum = util::Checksum64(&h, offsetof(FileHeader, header_checksum));
    std::memcpy(bytes.data(), &h, sizeof h);
    WriteAll(p, bytes);
    ASSERT_TRUE(LutFile::Open(p).ok());
  }
  FileHeader h = h0;
  h.c_rank = 200;  // cspace_dims() read 200 entries of a 6-entry array
  expect_error(h, good, "C-space rank 200");
  h = h0;
  h.c_dims[0] = 1;  // runs beyond the C-space (ccells no longer the product)
  expect_error(h, good, "not the product of the C-space dims");
  h = h0;
  h.c_dims[0] = h.c_dims[1] = 1;
  h.ccells = 1;  // consistent, but the runs are outside it
  expect_error(h, good, "run outside the C-space of 1 cells");
  h = h0;
  std::memset(h.robot, 'r', sizeof h.robot);  // printed with %s by lut info
  expect_error(h, good, "not NUL-terminated");
  h = h0;
  h.grid_cell = std::nan("");
  expect_error(h, good, "grid: ");
  h = h0;
  h.wcells += 1;
  h.shard_end += 1;
  expect_error(h, good, "is not the grid's cell count");
  h = h0;
  h.shard_end = h.wcells = ~uint64_t{0} >> 3;  // (cells + 1) * 8 wrapped to 0
  expect_error(h, good, "grid's cell count");
  // Index entries swapped: not monotone (a cell ending before it starts).
  {
    std::string bytes = good;
    uint64_t c = 1, a = 0, b = 0;
    for (;; ++c) {  // the first non-empty cell after cell 0
      std::memcpy(&a, bytes.data() + h0.index_offset + c * 8, 8);
      std::memcpy(&b, bytes.data() + h0.index_offset + (c + 1) * 8, 8);
      if (a < b) break;
    }
    std::memcpy(bytes.data() + h0.index_offset + c * 8, &b, 8);
    std::memcpy(bytes.data() + h0.index_offset + (c + 1) * 8, &a, 8);
    expect_error(h0, bytes, absl::StrCat("index not monotone at cell ", c));
  }
  // A cell whose last varint does not end (continuation bit on its last byte).
  {
    std::string bytes = good;
    uint64_t c = 0, begin = 0, end = 0;
    for (;; ++c) {
      std::memcpy(&begin, bytes.data() + h0.index_offset + c * 8, 8);
      std::memcpy(&end, bytes.data() + h0.index_offset + (c + 1) * 8, 8);
      if (end > begin) break;
    }
    bytes[sizeof(FileHeader) + end - 1] =
        static_cast<char>(bytes[sizeof(FileHeader) + end - 1] | 0x80);
    expect_error(h0, bytes, absl::StrCat("cell ", c, ": malformed run"));
  }
}

TEST(LutFile, ContentHashCoversToolGridAndBodies) {
  const auto robot = Scara();
  auto with_tool = Scara();
  auto tool = robot::Part::Load("robots/tools/suction-gripper.yaml");
  ASSERT_TRUE(tool.ok());
  ASSERT_TRUE(with_tool.Attach(*tool).ok());
  auto g2 = SmallGrid();
  g2.cell_m = 0.04;
  const auto h = ContentHashHex(robot, SmallGrid(), {});
  EXPECT_NE(h, ContentHashHex(with_tool, SmallGrid(), {}));
  EXPECT_NE(h, ContentHashHex(robot, g2, {}));
  EXPECT_NE(h, ContentHashHex(robot, SmallGrid(), {.robot = true, .parts = false}));
  EXPECT_EQ(h, ContentHashHex(Scara(), SmallGrid(), {}));
}

TEST(SideFile, WriteThenReadRoundTrips) {
  const std::string path = Build("side.lut", 2);
  BuildStats stats;
  stats.seconds = 1.25;
  stats.threads = 3;
  ASSERT_TRUE(WriteSideFile(path, stats).ok());
  const absl::StatusOr<SideFile> dut = ReadSideFile(path);
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto lut = LutFile::Open(path);
  ASSERT_TRUE(lut.ok()) << lut.status();
  EXPECT_EQ(dut->robot, lut->header().robot);
  EXPECT_EQ(dut->content_hash, lut->content_hash_hex());
  EXPECT_EQ(dut->grid_dims, SmallGrid().dims);
  EXPECT_EQ(dut->cell_m, 0.05);
  EXPECT_EQ(dut->cspace_dims, lut->cspace_dims());
  EXPECT_EQ(dut->runs, lut->header().total_runs);
  EXPECT_EQ(dut->bytes, lut->file_bytes());
  EXPECT_EQ(dut->build_seconds, 1.25);
  EXPECT_EQ(dut->threads, 3);
  // The text form round-trips too, including a name that needs escaping.
  SideFile odd = *dut;
  odd.robot = "a \"quoted\" \\ name";
  const absl::StatusOr<SideFile> again = ParseSideFile(SideFileJson(odd), "odd.json");
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->robot, odd.robot);
  EXPECT_EQ(ReadSideFile(Dir() + "/no-such.lut").status().code(), absl::StatusCode::kNotFound);
}

TEST(SideFile, MalformedFilesAreRejectedWithTheField) {
  const std::string good =
      "{\"robot\":\"r\",\"content_hash\":\"ab\",\"grid_dims\":[2,3,4],\"cell_m\":0.05,"
      "\"cspace_dims\":[36,36],\"runs\":7,\"bytes\":99,\"build_seconds\":0.5,\"threads\":2}";
  ASSERT_TRUE(ParseSideFile(good, "s.json").ok()) << ParseSideFile(good, "s.json").status();
  struct Case {
    std::string from, to, expect;
  };
  const std::vector<Case> cases = {
      {"\"runs\":7", "\"runs\":\"many\"", "s.json:1:"},
      {"\"runs\":7", "\"runs\":-1", "side file.runs: expected a count"},
      {"\"grid_dims\":[2,3,4]", "\"grid_dims\":[2,3]", "side file.grid_dims: expected a list of 3"},
      {"\"cspace_dims\":[36,36]", "\"cspace_dims\":[36,{}]", "side file.cspace_dims[1]"},
      {"\"build_seconds\":0.5", "\"build_secs\":0.5", "unknown field"},
      {"\"threads\":2}", "\"threads\":2", "YAML syntax error"},
      {"\"cell_m\":0.05", "\"cell_m\":[0.05]", "side file.cell_m: expected a number"},
  };
  for (const Case& c : cases) {
    std::string text = good;
    ASSERT_NE(text.find(c.from), std::string::npos) << c.from;
    text.replace(text.find(c.from), c.from.size(), c.to);
    const absl::StatusOr<SideFile> dut = ParseSideFile(text, "s.json");
    ASSERT_FALSE(dut.ok()) << text;
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(dut.status().message().find(c.expect), std::string::npos)
        << "got: " << dut.status().message() << "\nwant: " << c.expect;
  }
}

}  // namespace
}  // namespace ilot::lut
