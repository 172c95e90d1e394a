# Sensor frames: below the producers (simulator, drivers) and the consumers (perception).
find_package(OpenCV REQUIRED COMPONENTS core)
ilot_library(NAME sensors SOURCES src/sensor_frame.cc DEPS ${OpenCV_LIBS})
target_include_directories(ilot_sensors SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
ilot_test(NAME sensors_test SOURCES test/sensor_frame_test.cc DEPS ilot::sensors)
