ilot_library(NAME cspace
  SOURCES src/run_source.cc src/cspace_projection.cc
  DEPS ilot::lut ilot::robot ilot::grid absl::status absl::statusor absl::strings)
ilot_test(NAME cspace_test SOURCES test/cspace_projection_test.cc DEPS ilot::cspace)
