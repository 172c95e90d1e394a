#include "ilot/sensors/sensor_frame.h"

namespace ilot::sensors {

const char* ToString(SensorKind kind) {
  switch (kind) {
    case SensorKind::kTof:
      return "tof";
    case SensorKind::kRgb:
      return "rgb";
    case SensorKind::kLidar:
      return "lidar";
  }
  return "?";
}

}  // namespace ilot::sensors
