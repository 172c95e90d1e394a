find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
ilot_library(NAME scenario
  SOURCES src/scenario.cc src/cell_simulator.cc src/perception_rig.cc src/rawlog.cc
          src/safety_setup.cc src/people_scripts.cc
  DEPS ilot::sensors ilot::sim ilot::robot ilot::risk ilot::perception ilot::util yaml-cpp Eigen3::Eigen
       absl::status absl::statusor absl::strings absl::str_format)
ilot_test(NAME scenario_test SOURCES test/scenario_test.cc test/safety_setup_test.cc
  DEPS ilot::scenario)
ilot_test(NAME people_scripts_test SOURCES test/people_scripts_test.cc DEPS ilot::scenario)
