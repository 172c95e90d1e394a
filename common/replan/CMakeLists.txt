ilot_library(NAME replan SOURCES src/replanner.cc
  DEPS ilot::maps ilot::planning ilot::planning_near ilot::trajectory ilot::robot ilot::util absl::status absl::statusor absl::strings)
ilot_test(NAME replan_test SOURCES test/replanner_test.cc DEPS ilot::replan)
