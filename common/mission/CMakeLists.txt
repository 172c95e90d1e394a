find_package(PkgConfig REQUIRED)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
ilot_library(NAME mission
  SOURCES src/mission.cc src/validate.cc src/mission_store.cc src/executor.cc
  DEPS ilot::scenario ilot::robot ilot::util PkgConfig::SQLITE3 absl::status absl::statusor
       absl::strings absl::str_format)
ilot_test(NAME mission_test
  SOURCES test/mission_store_test.cc test/validate_test.cc test/executor_test.cc
  DEPS ilot::mission)
