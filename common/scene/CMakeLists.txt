find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
ilot_library(NAME scene
  SOURCES src/scene.cc src/workspace_clearance.cc src/pipeline.cc src/render.cc
  DEPS ilot::maps ilot::cspace ilot::edt ilot::skeleton ilot::planning ilot::trajectory ilot::lut
       ilot::robot ilot::robot_fcl yaml-cpp ${OpenCV_LIBS} absl::status absl::statusor absl::strings absl::str_format)
target_include_directories(ilot_scene SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
ilot_test(NAME scene_test SOURCES test/scene_test.cc DEPS ilot::scene)
