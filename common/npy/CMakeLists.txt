ilot_library(NAME npy
  SOURCES src/npy.cc
  DEPS absl::status absl::statusor absl::strings)
ilot_test(NAME npy_test SOURCES test/npy_test.cc DEPS ilot::npy)
