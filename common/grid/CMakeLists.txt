ilot_library(NAME grid
  SOURCES src/workspace_grid.cc
  DEPS ilot::util Eigen3::Eigen absl::status absl::statusor absl::strings absl::str_format)
