ilot_library(NAME lut
  SOURCES src/cell_projector.cc src/lut_file.cc src/brute_force.cc src/lut_request.cc
  DEPS ilot::robot ilot::robot_fcl ilot::grid ilot::util absl::status absl::statusor absl::strings absl::str_format Threads::Threads)
ilot_test(NAME lut_test SOURCES test/cell_projector_test.cc test/lut_file_test.cc DEPS ilot::lut)
