#include <gtest/gtest.h>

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

TEST(Cli, FlagsAndPositionals) {
  const cli::Args args{"build", "--robot", "r.yaml", "--quick", "--out=x.lut", "extra"};
  EXPECT_EQ(cli::FlagOr(args, "--robot", ""), "r.yaml");
  EXPECT_EQ(cli::FlagOr(args, "--out", ""), "x.lut");
  EXPECT_TRUE(cli::HasFlag(args, "--quick"));
  EXPECT_FALSE(cli::Flag(args, "--grid").has_value());
  EXPECT_EQ(cli::Positionals(args, {"--quick"}), (cli::Args{"build", "extra"}));
}

}  // namespace
}  // namespace ilot::util
