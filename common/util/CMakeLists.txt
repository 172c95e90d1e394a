ilot_library(NAME util
  SOURCES src/clock.cc src/cli.cc src/hash.cc src/mapped_file.cc src/progress.cc src/atomic_file.cc src/yaml_reader.cc src/text_file.cc src/parallel.cc src/subprocess.cc src/rate_limit.cc
  DEPS absl::status absl::statusor absl::strings absl::str_format yaml-cpp Eigen3::Eigen OpenSSL::Crypto PkgConfig::XXHASH Threads::Threads)
ilot_test(NAME util_test SOURCES test/util_test.cc test/clock_test.cc test/subprocess_test.cc test/rate_limit_test.cc
  test/large_buffers_test.cc DEPS ilot::util)
