# ilot-bench: one binary, one sub-command per benchmark file (each *_bench.cc registers itself
# through ilot::cli::Registrar). Benchmarks print one JSON object per line on stdout.
file(GLOB _bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
add_executable(ilot-bench ilot_bench.cc ${_bench_sources})
ilot_warnings(ilot-bench)
target_link_libraries(ilot-bench PRIVATE ilot::util)
foreach(lib robot lut npy edt skeleton planning planning_near trajectory cspace perception sim scene scenario
    risk replan)
  if(TARGET ilot_${lib})
    target_link_libraries(ilot-bench PRIVATE ilot::${lib})
  endif()
endforeach()
# Extra third-party libraries a benchmark compares against (one file per bench, optional).
file(GLOB _bench_deps ${CMAKE_CURRENT_SOURCE_DIR}/*_deps.cmake)
foreach(f IN LISTS _bench_deps)
  include(${f})
endforeach()

# Quick benchmark runs as CTest smoke tests: the real code, reduced sizes, JSON on stdout.
foreach(b lut edt perception sim scenarios safety e2e near)
  add_test(NAME bench_${b}_quick COMMAND ilot-bench ${b} --quick WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(bench_${b}_quick PROPERTIES LABELS bench TIMEOUT 600 RUN_SERIAL TRUE)
endforeach()
