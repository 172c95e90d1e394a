# `ilot-bench planners` / `replan` (bench/planners_bench.cc, bench/replan_bench.cc): the offline
# scene pipeline and OpenCV drawing for the plot.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
target_include_directories(ilot-bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ilot-bench PRIVATE ilot::scene ilot::replan ${OpenCV_LIBS})
foreach(b planners replan)
  add_test(NAME bench_${b}_quick COMMAND ilot-bench ${b} --quick WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(bench_${b}_quick PROPERTIES LABELS bench TIMEOUT 600 RUN_SERIAL TRUE)
endforeach()
