ilot_library(NAME robot
  SOURCES src/shapes.cc src/robot_model.cc src/inverse_kinematics.cc
  DEPS ilot::grid ilot::util Eigen3::Eigen yaml-cpp absl::status absl::statusor absl::strings absl::str_format)
# FCL geometry of the robot's shapes: only for the offline tools (LUT builder, workspace
# clearance); the online services link ilot::robot without FCL.
ilot_library(NAME robot_fcl
  SOURCES src/fcl_geometry.cc
  DEPS ilot::robot fcl)
ilot_test(NAME robot_test SOURCES test/robot_test.cc DEPS ilot::robot mrpt::kinematics)
