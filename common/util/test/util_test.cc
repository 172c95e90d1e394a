#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "ilot/util/atomic_file.h"
#include "ilot/util/cli.h"
#include "ilot/util/hash.h"
#include "ilot/util/mapped_file.h"
#include "ilot/util/parallel.h"
#include "ilot/util/text_file.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::util {
namespace {

std::filesystem::path TempDir() {
  auto dir =
      std::filesystem::temp_directory_path() / ("ilot_util_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(ParallelFor, RunsEveryUnitOnceFromConcurrentCallers) {
  for (const int threads : {1, 2, 4, 0}) {
    for (const std::int64_t units : {0, 1, 3, 64, 1000}) {
      std::vector<std::atomic<int>> hits_a(static_cast<size_t>(units)),
          hits_b(static_cast<size_t>(units));
      std::thread other([&] {
        ilot::util::ParallelFor(units, threads,
                                [&](std::int64_t u) { hits_b[static_cast<size_t>(u)]++; });
      });
      ilot::util::ParallelFor(units, threads,
                              [&](std::int64_t u) { hits_a[static_cast<size_t>(u)]++; });
      other.join();
      for (std::int64_t u = 0; u < units; ++u) {
        ASSERT_EQ(hits_a[static_cast<size_t>(u)].load(), 1) << threads << " threads, unit " << u;
        ASSERT_EQ(hits_b[static_cast<size_t>(u)].load(), 1) << threads << " threads, unit " << u;
      }
    }
  }
}

TEST(Sha256, KnownVector) {
  Sha256 dut;
  dut.Update("abc");
  EXPECT_EQ(dut.HexDigest(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Checksum64, StreamEqualsOneShot) {
  std::string data(10000, 'x');
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>(i * 7);
  Checksum64Stream dut;
  dut.Update(data.data(), 1234);
  dut.Update(data.data() + 1234, data.size() - 1234);
  EXPECT_EQ(dut.Digest(), Checksum64(data.data(), data.size()));
  data[5000] ^= 1;
  EXPECT_NE(dut.Digest(), Checksum64(data.data(), data.size()));
}

TEST(AtomicFileWriter, NothingUnderFinalNameUntilCommit) {
  const auto path = (TempDir() / "a.bin").string();
  std::filesystem::remove(path);
  {
    AtomicFileWriter dut(path);
    dut.Write("hello", 5);
    EXPECT_FALSE(std::filesystem::exists(path));
    // destroyed without Commit: abandoned
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ(RemoveStaleTempFiles(TempDir().string()), 0);
  AtomicFileWriter dut(path);
  dut.Write("hello", 5);
  dut.WriteAt(0, "J", 1);
  ASSERT_TRUE(dut.Commit().ok());
  auto m = MappedFile::Open(path);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(m->bytes().data()), m->bytes().size()),
            "Jello");
}

TEST(MappedFile, MissingFileIsNotFound) {
  auto m = MappedFile::Open("/nonexistent/ilot/file");
  EXPECT_EQ(m.status().code(), absl::StatusCode::kNotFound);
}

// A directory was "mmap failed: No such device"; a FIFO blocked the open (a FIFO as --lut hung
// the service's start-up): both are InvalidArgument saying what the path is, at once.
TEST(MappedFile, DirectoriesAndFifosAreRefusedClearly) {
  const std::string dir = (TempDir() / "mapped_dir").string();
  std::filesystem::create_directories(dir);
  auto d = MappedFile::Open(dir);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(d.status().message().find("is a directory"), std::string::npos) << d.status();
  const std::string fifo = (TempDir() / "mapped_fifo").string();
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto f = MappedFile::Open(fifo);  // returns: no writer needed
  EXPECT_EQ(f.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(f.status().message().find("not a regular file"), std::string::npos) << f.status();
  std::filesystem::remove(fifo);
}

TEST(Cli, FlagsAndPositionals) {
  const cli::Args args{"build", "--robot", "r.yaml", "--quick", "--out=x.lut", "extra"};
  EXPECT_EQ(cli::FlagOr(args, "--robot", ""), "r.yaml");
  EXPECT_EQ(cli::FlagOr(args, "--out", ""), "x.lut");
  EXPECT_TRUE(cli::HasFlag(args, "--quick"));
  EXPECT_FALSE(cli::Flag(args, "--grid").has_value());
  EXPECT_EQ(cli::Positionals(args, {"--quick"}), (cli::Args{"build", "extra"}));
}

TEST(Cli, ParseDoubleTakesWholeFiniteNumbersOnly) {
  EXPECT_EQ(*cli::ParseDouble("1.5", "--delta"), 1.5);
  EXPECT_EQ(*cli::ParseDouble("-2e-3", "--delta"), -2e-3);
  for (const std::string bad : {"", "x", "2x", "1.5 ", " 1", "nan", "inf", "-inf", "1e999"}) {
    const absl::StatusOr<double> dut = cli::ParseDouble(bad, "--delta");
    ASSERT_FALSE(dut.ok()) << "'" << bad << "'";
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(dut.status().message().find("--delta"), std::string::npos) << dut.status();
  }
}

TEST(Cli, ParseIntChecksRangeAndJunk) {
  EXPECT_EQ(*cli::ParseInt("42", "--shards"), 42);
  EXPECT_EQ(*cli::ParseInt("-7", "--n", -10, 10), -7);
  for (const std::string bad : {"", "1.5", "3x", "0x10", "99999999999999999999"}) {
    EXPECT_FALSE(cli::ParseInt(bad, "--shards").ok()) << "'" << bad << "'";
  }
  const absl::StatusOr<int64_t> high = cli::ParseInt("11", "--n", 0, 10);
  ASSERT_FALSE(high.ok());
  EXPECT_NE(high.status().message().find("outside [0, 10]"), std::string::npos) << high.status();
}

TEST(Cli, FlagIntAndFlagDouble) {
  const cli::Args args{"--threads", "4", "--kh=abc", "--big", "5000000000"};
  EXPECT_EQ(*cli::FlagInt(args, "--threads", 1, 1, 64), 4);
  EXPECT_EQ(*cli::FlagInt(args, "--missing", 7), 7);
  EXPECT_FALSE(cli::FlagInt(args, "--big", 1).ok());  // beyond int
  EXPECT_EQ(*cli::FlagDouble(args, "--missing", 1.5), 1.5);
  const absl::StatusOr<double> kh = cli::FlagDouble(args, "--kh", 1.5);
  ASSERT_FALSE(kh.ok());
  EXPECT_EQ(kh.status().message(), "--kh: 'abc' is not a number");
}

TEST(ReadTextFile, ReadsFilesAndNamesMissingOnesAndDirectories) {
  const auto path = (TempDir() / "t.txt").string();
  {
    std::ofstream out(path, std::ios::binary);
    out << "a: 1\n";
  }
  EXPECT_EQ(*ReadTextFile(path), "a: 1\n");
  const absl::StatusOr<std::string> missing = ReadTextFile(path + ".nope");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("t.txt.nope: no such file"), std::string::npos)
      << missing.status();
  const absl::StatusOr<std::string> dir = ReadTextFile(TempDir().string());
  EXPECT_EQ(dir.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(dir.status().message().find("is a directory"), std::string::npos) << dir.status();
}

// One reader for robot, scene, scenario and LUT side files: type errors are Status values
// naming file:line:column, never a YAML::TypedBadConversion.
absl::StatusOr<double> ReadRadius(const std::string& text) {
  return ReadYaml<double>(
      text, "t.yaml", [](const YamlReader& rd, const YAML::Node& root) -> absl::StatusOr<double> {
        ILOT_RETURN_IF_ERROR(rd.Keys(root, "t", {"radius", "names"}));
        std::vector<std::string> names;
        ILOT_ASSIGN_OR_RETURN(names, rd.Names(root, "names", "t"));
        return rd.Positive(root, "radius", "t", std::nullopt);
      });
}

TEST(YamlReader, TypeErrorsNameFileLineColumn) {
  EXPECT_EQ(*ReadRadius("radius: 0.5\n"), 0.5);
  struct Case {
    std::string yaml, expect;
  };
  const std::vector<Case> cases = {
      {"radius: abc\n", "t.yaml:1:9: t.radius: expected a number"},
      {"radius: [1, 2]\n", "t.yaml:1:9: t.radius: expected a number"},
      {"radius: {a: 1}\n", "t.yaml:1:9: t.radius: expected a number"},
      {"radius: .nan\n", "t.yaml:1:9: t.radius: must be a finite number"},
      {"radius: -1\n", "t.yaml:1:9: t.radius: must be > 0, got -1"},
      {"radius: 1\nnames: [a, [b]]\n", "t.yaml:2:12: t.names[1]: expected a name"},
      {"radius: 1\n[a, b]: 2\n", "t.yaml:2:1: t: expected a name, not a list or a map"},
      {"radius: 1\nradios: 2\n", "t.yaml:2:1: t.radios: unknown field"},
      // Found by tests/fuzz/scene_yaml_fuzz: a second `name:` was silently ignored.
      {"radius: 1\nnames: [a]\nradius: 2\n", "t.yaml:3:1: t.radius: duplicate field"},
      {"- 1\n", "t.yaml: expected a YAML map"},
      {"radius: [1\n", "t.yaml:2:1: YAML syntax error"},
      {"names: [a]\n", "t.radius: required field is missing"},
  };
  for (const Case& c : cases) {
    const absl::StatusOr<double> dut = ReadRadius(c.yaml);
    ASSERT_FALSE(dut.ok()) << c.yaml;
    EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(dut.status().message().find(c.expect), std::string::npos)
        << "got: " << dut.status().message() << "\nwant: " << c.expect;
  }
}

TEST(YamlReader, LeftoverYamlExceptionsBecomeStatus) {
  // A reader that converts without checking: ReadYaml still returns file:line:col.
  const absl::StatusOr<int> dut =
      ReadYaml<int>("n: [1, 2]\n", "u.yaml",
                    [](const YamlReader&, const YAML::Node& root) -> absl::StatusOr<int> {
                      return root["n"].as<int>();
                    });
  ASSERT_FALSE(dut.ok());
  EXPECT_EQ(dut.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(dut.status().message().rfind("u.yaml:1:4: ", 0), 0u) << dut.status();
}

}  // namespace
}  // namespace ilot::util
