# Helpers shared by every target: one warning policy, one way to declare libraries and tests.

set(ILOT_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Wunused -Woverloaded-virtual -Wdouble-promotion -Wformat=2
    -Wimplicit-fallthrough -Werror
    # GCC 12 at -O3 reports false positives inside libstdc++ string code (GCC bug 105329).
    -Wno-restrict)

# ilot_warnings(target): apply the project's warning policy.
function(ilot_warnings target)
  target_compile_options(${target} PRIVATE ${ILOT_WARNINGS})
endfunction()

# ilot_library(NAME name SOURCES ... DEPS ...): a library in common/<name> with include/ public.
function(ilot_library)
  cmake_parse_arguments(A "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_library(ilot_${A_NAME} ${A_SOURCES})
  add_library(ilot::${A_NAME} ALIAS ilot_${A_NAME})
  target_include_directories(ilot_${A_NAME} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ilot_${A_NAME} PUBLIC ${A_DEPS})
  ilot_warnings(ilot_${A_NAME})
endfunction()

# ilot_test(NAME name SOURCES ... DEPS ... [LABELS ...]): a gtest binary registered with CTest.
function(ilot_test)
  cmake_parse_arguments(A "" "NAME;TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS} GTest::gtest GTest::gtest_main GTest::gmock)
  set_target_properties(${A_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  ilot_warnings(${A_NAME})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 600)
  endif()
  add_test(NAME ${A_NAME} COMMAND ${A_NAME} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(${A_NAME} PROPERTIES TIMEOUT ${A_TIMEOUT} LABELS "${A_LABELS}")
endfunction()
