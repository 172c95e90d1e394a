add_library(planning_service STATIC planning_service.cc)
ilot_warnings(planning_service)
target_include_directories(planning_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(planning_service PUBLIC ilot::proto ilot::rpc_server ilot::rpc_client
                                              ilot::replan ilot::cspace_runs ilot::cspace)
add_executable(planning main.cc)
ilot_warnings(planning)
target_link_libraries(planning PRIVATE planning_service)
ilot_test(NAME planning_service_test SOURCES test/planning_service_test.cc DEPS planning_service)
