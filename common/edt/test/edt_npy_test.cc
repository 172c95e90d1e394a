#include "ilot/edt/edt_npy.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "ilot/npy/npy.h"

namespace ilot::edt {
namespace {

namespace fs = std::filesystem;

class DistanceNpyFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ilot_edt_npy_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::vector<float> ReadFloats(const std::string& path) const {
    auto a = npy::ReadNpy(path);
    EXPECT_TRUE(a.ok()) << a.status();
    if (!a.ok()) return {};
    EXPECT_EQ(a->dtype, "float32");
    std::vector<float> v(a->data.size() / 4);
    std::memcpy(v.data(), a->data.data(), a->data.size());
    return v;
  }
  fs::path dir_;
};

TEST_F(DistanceNpyFileTest, WritesFloatDistancesWithWeightsAndPeriodicAxes) {
  // 2 x 8 grid, one obstacle at (0, 1); axis 1 periodic, weights (3, 1).
  std::vector<uint8_t> grid(16, 0);
  grid[1] = 1;
  ASSERT_TRUE(npy::WriteNpy(Path("g.npy"), "bool", {2, 8}, grid.data()).ok());
  NpyDistanceRequest dut{.in = Path("g.npy"),
                         .out = Path("d.npy"),
                         .weights = "3,1",
                         .periodic = "0,1",
                         .options = {}};
  ASSERT_TRUE(DistanceNpyFile(dut).ok());
  const auto d = ReadFloats(Path("d.npy"));
  ASSERT_EQ(d.size(), 16U);
  EXPECT_EQ(d[1], 0.0F);
  EXPECT_EQ(d[7], 2.0F);  // wraps 7 -> 0 -> 1
  EXPECT_EQ(d[5], 4.0F);  // 5 -> 1 either way round
  EXPECT_EQ(d[8 + 1], 3.0F);
  EXPECT_EQ(d[8 + 7], std::sqrt(13.0F));
  auto shape = npy::ReadNpy(Path("d.npy"));
  ASSERT_TRUE(shape.ok());
  EXPECT_EQ(shape->shape, (std::vector<int64_t>{2, 8}));
}

TEST_F(DistanceNpyFileTest, DefaultsAreUnitWeightsNoWrap) {
  std::vector<uint8_t> grid(10, 0);
  grid[0] = 7;  // any nonzero value is an obstacle
  ASSERT_TRUE(npy::WriteNpy(Path("g.npy"), "uint8", {10}, grid.data()).ok());
  ASSERT_TRUE(DistanceNpyFile({.in = Path("g.npy"), .out = Path("d.npy")}).ok());
  const auto d = ReadFloats(Path("d.npy"));
  ASSERT_EQ(d.size(), 10U);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(d[static_cast<size_t>(i)], static_cast<float>(i));
}

TEST_F(DistanceNpyFileTest, RejectsBadInputsWithClearErrors) {
  const std::vector<uint8_t> ok(8, 1);
  const std::vector<uint8_t> zeros(8, 0);
  const float f[8] = {};
  ASSERT_TRUE(npy::WriteNpy(Path("ok.npy"), "uint8", {2, 4}, ok.data()).ok());
  ASSERT_TRUE(npy::WriteNpy(Path("f32.npy"), "float32", {2, 4}, f).ok());
  ASSERT_TRUE(npy::WriteNpy(Path("empty.npy"), "uint8", {2, 0}, nullptr).ok());
  ASSERT_TRUE(npy::WriteNpy(Path("scalar.npy"), "uint8", {}, ok.data()).ok());
  ASSERT_TRUE(npy::WriteNpy(Path("free.npy"), "uint8", {2, 4}, zeros.data()).ok());
  {
    std::string fortran = *npy::SerializeNpy("uint8", {2, 4}, ok.data());
    const auto at = fortran.find("False");
    fortran.replace(at, 5, "True ");
    std::ofstream(Path("fortran.npy"), std::ios::binary) << fortran;
  }
  struct Case {
    NpyDistanceRequest req;
    std::string expect;
  };
  const std::string out = Path("out.npy");
  const std::vector<Case> cases = {
      {{.in = Path("f32.npy"), .out = out}, "dtype float32 not supported"},
      {{.in = Path("fortran.npy"), .out = out}, "fortran_order"},
      {{.in = Path("empty.npy"), .out = out}, "empty axis"},
      {{.in = Path("scalar.npy"), .out = out}, "0 dimensions"},
      {{.in = Path("free.npy"), .out = out}, "no obstacle"},
      {{.in = Path("missing.npy"), .out = out}, "cannot open"},
      {{.in = Path("ok.npy"), .out = out, .weights = "1"}, "--weights has 1 values"},
      {{.in = Path("ok.npy"), .out = out, .weights = "1,x"}, "'x' is not a positive number"},
      {{.in = Path("ok.npy"), .out = out, .weights = "1,-2"}, "'-2' is not a positive number"},
      {{.in = Path("ok.npy"), .out = out, .periodic = "0,2"}, "'2' is not 0 or 1"},
      {{.in = Path("ok.npy"), .out = out, .periodic = "1,0,1"}, "--periodic has 3 values"},
  };
  for (const auto& c : cases) {
    const absl::Status st = DistanceNpyFile(c.req);
    EXPECT_FALSE(st.ok()) << c.expect;
    EXPECT_NE(st.message().find(c.expect), std::string::npos) << st;
  }
  EXPECT_FALSE(fs::exists(out));
  // > 6 dims is rejected by the reader already.
  EXPECT_FALSE(npy::WriteNpy(Path("r7.npy"), "uint8", {1, 1, 1, 1, 1, 1, 1}, ok.data()).ok());
}

TEST(ParseFlagsTest, ParsesLists) {
  auto w = ParseWeights("1, 2.5,0.25");
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(*w, (std::vector<float>{1.0F, 2.5F, 0.25F}));
  auto p = ParsePeriodic("0,1,true,False");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(*p, (std::vector<bool>{false, true, true, false}));
  EXPECT_TRUE(ParseWeights("")->empty());
  EXPECT_FALSE(ParseWeights("1,,2").ok());
  EXPECT_FALSE(ParsePeriodic("yes").ok());
}

}  // namespace
}  // namespace ilot::edt
