#include "ilot/npy/npy.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace ilot::npy {
namespace {

namespace fs = std::filesystem;

class NpyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ilot_npy_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void WriteRaw(const std::string& name, const std::string& bytes) const {
    std::ofstream(Path(name), std::ios::binary) << bytes;
  }
  static bool HaveNumpy() {
    return std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0;
  }
  fs::path dir_;
};

// A raw v1 file with a hand-written header (padded to 64 bytes) and `data` appended.
std::string RawNpy(const std::string& dict, const std::string& data, int version = 1) {
  std::string header = dict;
  const size_t prefix = version == 1 ? 10 : 12;
  header.append((64 - (prefix + header.size() + 1) % 64) % 64, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY", 6);
  out.push_back(static_cast<char>(version));
  out.push_back(0);
  const size_t n = header.size();
  for (size_t i = 0; i < prefix - 8; ++i) out.push_back(static_cast<char>((n >> (8 * i)) & 0xff));
  return out + header + data;
}

TEST_F(NpyTest, RoundTripsEveryDtypeAndRank) {
  std::mt19937 rng(7);
  for (const std::string dtype : {"uint8", "bool", "int32", "float32"}) {
    for (int rank = 0; rank <= kMaxNpyDims; ++rank) {
      std::vector<int64_t> shape;
      for (int i = 0; i < rank; ++i) shape.push_back(1 + static_cast<int64_t>(rng() % 4));
      NpyArray want{dtype, shape, {}};
      want.data.resize(static_cast<size_t>(want.Elements() * ItemSize(dtype)));
      for (auto& b : want.data) b = static_cast<uint8_t>(dtype == "bool" ? rng() % 2 : rng());
      const std::string path = Path(dtype + std::to_string(rank) + ".npy");
      ASSERT_TRUE(WriteNpy(path, want).ok());
      auto dut = ReadNpy(path);
      ASSERT_TRUE(dut.ok()) << dut.status();
      EXPECT_EQ(dut->dtype, dtype);
      EXPECT_EQ(dut->shape, shape);
      EXPECT_EQ(dut->data, want.data);
      EXPECT_EQ(fs::file_size(path) % 64, want.data.size() % 64) << "data not 64-byte aligned";
    }
  }
}

TEST_F(NpyTest, ZeroSizedArray) {
  ASSERT_TRUE(WriteNpy(Path("z.npy"), "float32", {3, 0, 2}, nullptr).ok());
  auto dut = ReadNpy(Path("z.npy"));
  ASSERT_TRUE(dut.ok()) << dut.status();
  EXPECT_EQ(dut->shape, (std::vector<int64_t>{3, 0, 2}));
  EXPECT_TRUE(dut->data.empty());
}

TEST_F(NpyTest, ReadsVersion2Header) {
  const float v[3] = {1.5F, -2.0F, 3.25F};
  WriteRaw("v2.npy", RawNpy("{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }",
                            std::string(reinterpret_cast<const char*>(v), sizeof(v)), 2));
  auto dut = ReadNpy(Path("v2.npy"));
  ASSERT_TRUE(dut.ok()) << dut.status();
  ASSERT_EQ(dut->data.size(), sizeof(v));
  float got[3];
  std::memcpy(got, dut->data.data(), sizeof(got));
  EXPECT_EQ(got[2], 3.25F);
}

TEST_F(NpyTest, RejectsBadFilesWithClearMessages) {
  const std::string four(4, '\0');
  struct Case {
    std::string name, bytes, expect;
  };
  const std::vector<Case> cases = {
      {"f8.npy",
       RawNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }", std::string(8, '\0')),
       "unsupported dtype '<f8'"},
      {"be.npy", RawNpy("{'descr': '>f4', 'fortran_order': False, 'shape': (1,), }", four),
       "unsupported dtype '>f4'"},
      {"fortran.npy", RawNpy("{'descr': '|u1', 'fortran_order': True, 'shape': (2, 2), }", four),
       "fortran_order is True"},
      {"rank7.npy",
       RawNpy("{'descr': '|u1', 'fortran_order': False, 'shape': (1,1,1,1,1,1,1), }", "x"),
       "7 dimensions"},
      {"trunc.npy", RawNpy("{'descr': '<i4', 'fortran_order': False, 'shape': (2, 3), }", four),
       "truncated file"},
      {"trailing.npy", RawNpy("{'descr': '|u1', 'fortran_order': False, 'shape': (2,), }", "abc"),
       "unexpected bytes"},
      {"header.npy", RawNpy("{'descr': '|u1', 'fortran_order': False, 'shape': (2, }", "ab"),
       "bad header"},
      {"noshape.npy", RawNpy("{'descr': '|u1', 'fortran_order': False}", "ab"), "no tuple 'shape'"},
      {"magic.npy", "PK\x03\x04 not numpy", "bad magic"},
      {"short.npy",
       RawNpy("{'descr': '|u1', 'fortran_order': False, 'shape': (2,), }", "ab").substr(0, 30),
       "truncated file"},
  };
  for (const auto& c : cases) {
    WriteRaw(c.name, c.bytes);
    auto dut = ReadNpy(Path(c.name));
    ASSERT_FALSE(dut.ok()) << c.name;
    EXPECT_NE(dut.status().message().find(c.expect), std::string::npos) << dut.status();
    EXPECT_NE(dut.status().message().find(c.name), std::string::npos) << dut.status();
  }
  EXPECT_EQ(ReadNpy(Path("missing.npy")).status().code(), absl::StatusCode::kNotFound);
}

TEST_F(NpyTest, WriteRejectsUnsupported) {
  const uint8_t b[8] = {};
  EXPECT_FALSE(WriteNpy(Path("a.npy"), "float64", {1}, b).ok());
  EXPECT_FALSE(WriteNpy(Path("b.npy"), "uint8", {1, 1, 1, 1, 1, 1, 1}, b).ok());
  EXPECT_FALSE(WriteNpy(Path("c.npy"), "uint8", {-1}, b).ok());
  EXPECT_FALSE(WriteNpy(Path("d.npy"), NpyArray{"uint8", {3}, {1, 2}}).ok());
}

TEST_F(NpyTest, ReadsFilesWrittenByNumpy) {
  if (!HaveNumpy()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  const std::string script =
      "import numpy as np\n"
      "d = '" +
      dir_.string() +
      "'\n"
      "a = (np.arange(2*3*4).reshape(2,3,4) % 5).astype(np.uint8); np.save(d+'/u8.npy', a)\n"
      "np.save(d+'/b.npy', a > 2)\n"
      "np.save(d+'/i4.npy', (np.arange(6, dtype=np.int32) - 3).reshape(3, 2))\n"
      "np.save(d+'/f4.npy', np.linspace(-1, 1, 5, dtype=np.float32))\n"
      "np.save(d+'/f.npy', np.asfortranarray(a))\n"
      "np.save(d+'/f8.npy', np.zeros(3))\n"
      "np.lib.format.write_array(open(d+'/v2.npy','wb'), a, version=(2, 0))\n";
  std::ofstream(Path("gen.py")) << script;
  ASSERT_EQ(std::system(("/usr/bin/python3 " + Path("gen.py")).c_str()), 0);

  auto u8 = ReadNpy(Path("u8.npy"));
  ASSERT_TRUE(u8.ok()) << u8.status();
  EXPECT_EQ(u8->dtype, "uint8");
  EXPECT_EQ(u8->shape, (std::vector<int64_t>{2, 3, 4}));
  for (size_t i = 0; i < u8->data.size(); ++i) EXPECT_EQ(u8->data[i], i % 5);

  auto b = ReadNpy(Path("b.npy"));
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->dtype, "bool");
  for (size_t i = 0; i < b->data.size(); ++i) EXPECT_EQ(b->data[i], (i % 5 > 2) ? 1 : 0);

  auto i4 = ReadNpy(Path("i4.npy"));
  ASSERT_TRUE(i4.ok()) << i4.status();
  ASSERT_EQ(i4->data.size(), 24U);
  int32_t iv[6];
  std::memcpy(iv, i4->data.data(), sizeof(iv));
  EXPECT_EQ(iv[0], -3);
  EXPECT_EQ(iv[5], 2);

  auto f4 = ReadNpy(Path("f4.npy"));
  ASSERT_TRUE(f4.ok()) << f4.status();
  float fv[5];
  std::memcpy(fv, f4->data.data(), sizeof(fv));
  EXPECT_EQ(fv[0], -1.0F);
  EXPECT_EQ(fv[3], 0.5F);

  auto v2 = ReadNpy(Path("v2.npy"));
  ASSERT_TRUE(v2.ok()) << v2.status();
  EXPECT_EQ(v2->data, u8->data);

  EXPECT_NE(ReadNpy(Path("f.npy")).status().message().find("fortran_order"), std::string::npos);
  EXPECT_NE(ReadNpy(Path("f8.npy")).status().message().find("<f8"), std::string::npos);
}

TEST_F(NpyTest, NumpyReadsOurFiles) {
  if (!HaveNumpy()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  std::vector<float> f(2 * 3 * 4);
  for (size_t i = 0; i < f.size(); ++i) f[i] = static_cast<float>(i) * 0.5F;
  ASSERT_TRUE(WriteNpy(Path("ours.npy"), "float32", {2, 3, 4}, f.data()).ok());
  const std::string cmd =
      "/usr/bin/python3 -c \"import numpy as np; a = np.load('" + Path("ours.npy") +
      "'); assert a.dtype == np.float32 and a.shape == (2, 3, 4), (a.dtype, a.shape); "
      "assert (a.ravel() == np.arange(24) * 0.5).all()\"";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

}  // namespace
}  // namespace ilot::npy
