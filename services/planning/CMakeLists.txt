add_executable(planning main.cc planning_service.cc)
ilot_warnings(planning)
target_link_libraries(planning PRIVATE ilot::proto ilot::rpc_server ilot::rpc_client ilot::replan ilot::cspace_runs)
