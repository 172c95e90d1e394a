ilot_library(NAME edt
  SOURCES src/edt.cc src/edt_npy.cc
  DEPS ilot::npy ilot::util absl::status absl::statusor absl::strings Threads::Threads)
# sqrt without errno lets the final sqrt/fusion loop vectorise (inputs are never negative).
target_compile_options(ilot_edt PRIVATE -fno-math-errno)
ilot_test(NAME edt_test SOURCES test/edt_test.cc test/edt_npy_test.cc DEPS ilot::edt ilot::npy)
# Script test of `ilotctl edt` against SciPy (skipped without numpy/scipy). ilotctl is defined
# later (clients/), hence the generator expression and the guard on its source file.
if(EXISTS ${CMAKE_SOURCE_DIR}/clients/ilotctl/edt_cmd.cc AND EXISTS /usr/bin/python3)
  add_test(NAME edt_cli_test
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test/edt_cli_test.py
                   $<TARGET_FILE:ilotctl>)
  set_tests_properties(edt_cli_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS "script")
endif()
