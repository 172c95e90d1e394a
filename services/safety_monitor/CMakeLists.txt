add_library(ilot_safety_service safety_service.cc)
ilot_warnings(ilot_safety_service)
target_include_directories(ilot_safety_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ilot_safety_service PUBLIC ilot::proto ilot::proto_convert ilot::rpc_server
  ilot::rpc_client ilot::risk ilot::scenario)
add_executable(safety-monitor main.cc)
ilot_warnings(safety-monitor)
target_link_libraries(safety-monitor PRIVATE ilot_safety_service)
