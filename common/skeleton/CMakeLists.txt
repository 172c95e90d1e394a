ilot_library(NAME skeleton
  SOURCES src/grid_topology.cc src/delta_medial_axis.cc
  DEPS ilot::util absl::status absl::statusor absl::strings)
ilot_test(NAME skeleton_test SOURCES test/skeleton_test.cc DEPS ilot::skeleton)
