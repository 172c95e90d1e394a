# The PLC gateway: Modbus TCP (Debian's libmodbus) in front of the mission service.
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus)
add_library(ilot_plc_register_map register_map.cc)
add_library(ilot::plc_register_map ALIAS ilot_plc_register_map)
ilot_warnings(ilot_plc_register_map)
target_include_directories(ilot_plc_register_map PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ilot_plc_register_map PUBLIC absl::status absl::statusor absl::strings)
add_executable(ilot-plc-gateway main.cc plc_gateway.cc)
ilot_warnings(ilot-plc-gateway)
target_link_libraries(ilot-plc-gateway PRIVATE ilot_plc_register_map ilot::mes_client
  ilot::rpc_client ilot::util ilot::scenario PkgConfig::MODBUS)
ilot_test(NAME plc_register_map_test SOURCES test/register_map_test.cc
          DEPS ilot::plc_register_map)
