// Tool / part YAML (common/robot, Part::Parse), then attached to the UR5e as `ilotctl lut build
// --tool` does: a status or a model, never a crash.
#include <string>

#include "fuzz_util.h"
#include "ilot/robot/robot_model.h"

namespace {
const ilot::robot::RobotModel& Ur5e() {
  static const auto* robot = new ilot::robot::RobotModel(
      *ilot::robot::RobotModel::Parse(ilot::fuzz::SourceFile("robots/ur5e.yaml"), "ur5e.yaml"));
  return *robot;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto part = ilot::robot::Part::Parse(text, "fuzz.yaml");
  if (!part.ok()) return 0;
  ilot::robot::RobotModel robot = Ur5e();
  if (robot.Attach(*part).ok()) (void)robot.PlanningShapes(true, true);
  return 0;
}
