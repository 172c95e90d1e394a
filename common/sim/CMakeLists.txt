find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
ilot_library(NAME sim
  SOURCES src/scene.cc src/sensors.cc src/human.cc
  DEPS ilot::sensors Eigen3::Eigen absl::status absl::statusor ${OpenCV_LIBS})
target_include_directories(ilot_sim SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
ilot_test(NAME sim_test SOURCES test/sim_test.cc DEPS ilot::sim)
