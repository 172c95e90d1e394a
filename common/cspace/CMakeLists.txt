# The run-length codec is a library of its own: the planning service decodes C-space updates
# without linking the projection (LUTs, FCL).
ilot_library(NAME cspace_runs
  SOURCES src/cspace_runs.cc
  DEPS absl::status absl::statusor absl::strings)
ilot_library(NAME cspace
  SOURCES src/run_source.cc src/cspace_projection.cc src/label_policy.cc
  DEPS ilot::lut ilot::robot ilot::grid absl::status absl::statusor absl::strings)
ilot_test(NAME cspace_test SOURCES test/cspace_projection_test.cc DEPS ilot::cspace)
ilot_test(NAME cspace_runs_test SOURCES test/cspace_runs_test.cc DEPS ilot::cspace_runs)
# The policy test pins the label codes against perception's enum (a test-only dependency).
ilot_test(NAME cspace_label_policy_test SOURCES test/label_policy_test.cc
  DEPS ilot::cspace ilot::perception)
