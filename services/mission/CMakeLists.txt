add_library(ilot_mission_service mission_service.cc mission_convert.cc)
ilot_warnings(ilot_mission_service)
target_include_directories(ilot_mission_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ilot_mission_service PUBLIC ilot::proto ilot::rpc_server ilot::rpc_client
  ilot::mission ilot::scenario)
add_executable(mission main.cc)
ilot_warnings(mission)
target_link_libraries(mission PRIVATE ilot_mission_service)
