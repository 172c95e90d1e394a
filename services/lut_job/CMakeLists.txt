# The job manager is a library so that its unit test links the same code as the service.
add_library(ilot_lut_job_manager STATIC job_manager.cc)
target_include_directories(ilot_lut_job_manager PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ilot_lut_job_manager PUBLIC ilot::lut ilot::util)
ilot_warnings(ilot_lut_job_manager)

add_executable(lut-job main.cc lut_job_service.cc build_metrics.cc)
ilot_warnings(lut-job)
target_link_libraries(lut-job PRIVATE ilot_lut_job_manager ilot::proto ilot::proto_convert ilot::rpc_server ilot::rpc_client ilot::lut)
add_dependencies(lut-job ilotctl)  # the shard worker

# Fake workers (/bin/sh scripts) for failures, cancellation and bounds; ilotctl for a real build.
ilot_test(NAME lut_job_manager_test SOURCES test/job_manager_test.cc DEPS ilot_lut_job_manager)
target_compile_definitions(lut_job_manager_test PRIVATE ILOT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(lut_job_manager_test ilotctl)

# ilot_lut_builds_total{result}: a failed, a done and a cancelled build, each counted once.
ilot_test(NAME lut_job_build_metrics_test SOURCES test/build_metrics_test.cc build_metrics.cc
          DEPS ilot_lut_job_manager prometheus-cpp::core)
add_dependencies(lut_job_build_metrics_test ilotctl)
target_compile_definitions(lut_job_build_metrics_test PRIVATE ILOT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
