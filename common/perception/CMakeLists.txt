find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(octomap REQUIRED)
ilot_library(NAME perception
  SOURCES src/semantic_grid.cc src/depth_pyramid.cc src/people.cc src/grid_export.cc
  DEPS ilot::util ilot::grid Eigen3::Eigen absl::status absl::statusor absl::strings ${OpenCV_LIBS} ${OCTOMAP_LIBRARIES})
target_include_directories(ilot_perception SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_include_directories(ilot_perception SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
ilot_test(NAME perception_test SOURCES test/perception_test.cc DEPS ilot::perception ilot::sim)
