#include "ilot/sensors/sensor_frame.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace ilot::sensors {
namespace {

TEST(SensorFrame, KindNamesAreDistinctAndStable) {
  EXPECT_STREQ(ToString(SensorKind::kTof), "tof");
  EXPECT_STREQ(ToString(SensorKind::kRgb), "rgb");
  EXPECT_STREQ(ToString(SensorKind::kLidar), "lidar");
  const std::set<std::string> names = {ToString(SensorKind::kTof), ToString(SensorKind::kRgb),
                                       ToString(SensorKind::kLidar)};
  EXPECT_EQ(names.size(), 3U);
}

TEST(SensorFrame, DepthImageIsRowMajor) {
  const DepthImage dut{3, 2, {0, 1, 2, 3, 4, 5}};
  EXPECT_EQ(dut.at(0, 0), 0.0F);
  EXPECT_EQ(dut.at(2, 0), 2.0F);
  EXPECT_EQ(dut.at(0, 1), 3.0F);
  EXPECT_EQ(dut.at(2, 1), 5.0F);
}

}  // namespace
}  // namespace ilot::sensors
