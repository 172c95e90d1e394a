ilot_library(NAME risk
  SOURCES src/ssm.cc src/fischer.cc src/control_points.cc src/human_field.cc src/watchdog.cc
          src/safety_monitor.cc src/monitor_config.cc
  DEPS ilot::robot ilot::grid ilot::edt ilot::util yaml-cpp Eigen3::Eigen absl::status absl::statusor
       absl::strings)
ilot_test(NAME risk_test
  SOURCES test/ssm_test.cc test/fischer_test.cc test/human_field_test.cc test/watchdog_test.cc
          test/safety_monitor_test.cc
  DEPS ilot::risk)
