ilot_library(NAME robot
  SOURCES src/shapes.cc src/robot_model.cc src/inverse_kinematics.cc src/fcl_geometry.cc
  DEPS ilot::grid ilot::util fcl Eigen3::Eigen yaml-cpp absl::status absl::statusor absl::strings absl::str_format)
ilot_test(NAME robot_test SOURCES test/robot_test.cc DEPS ilot::robot mrpt::kinematics)
