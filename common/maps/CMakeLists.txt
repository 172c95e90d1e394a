# C-space distance maps: below both the online replanner and the offline scene pipeline, so the
# planning service links neither OpenCV nor FCL nor the LUT builder.
ilot_library(NAME maps
  SOURCES src/cspace_maps.cc
  DEPS ilot::planning ilot::edt ilot::robot ilot::trajectory absl::status absl::statusor absl::strings)
ilot_test(NAME maps_test SOURCES test/cspace_maps_test.cc DEPS ilot::maps)
