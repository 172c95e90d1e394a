ilot_library(NAME trajectory
  SOURCES src/trajectory.cc
  DEPS ilot::util Eigen3::Eigen absl::status absl::statusor absl::strings)
ilot_test(NAME trajectory_test SOURCES test/trajectory_test.cc DEPS ilot::trajectory)
