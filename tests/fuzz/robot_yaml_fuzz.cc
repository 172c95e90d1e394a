// Robot YAML (common/robot, RobotModel::Parse): a file either loads into a model whose derived
// quantities can be computed, or yields a status; never a crash, a hang or an exception.
#include <string>
#include <vector>

#include "ilot/robot/robot_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto robot = ilot::robot::RobotModel::Parse(text, "fuzz.yaml");
  if (!robot.ok()) return 0;
  (void)robot->CSpaceDims();
  (void)robot->CSpaceCells();
  const std::vector<double> q_plan(static_cast<size_t>(robot->planning_dofs()), 0.0);
  const std::vector<double> q = robot->FullConfig(q_plan);
  (void)robot->Forward(q);
  (void)robot->WorldShapes(q);
  (void)robot->PlanningShapes(true, true);
  return 0;
}
