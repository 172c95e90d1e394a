ilot_library(NAME util
  SOURCES src/cli.cc src/hash.cc src/mapped_file.cc src/progress.cc src/atomic_file.cc
  DEPS absl::status absl::statusor absl::strings OpenSSL::Crypto PkgConfig::XXHASH Threads::Threads)
ilot_test(NAME util_test SOURCES test/util_test.cc DEPS ilot::util)
