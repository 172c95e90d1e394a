# The MES client library (protos only) and its example program.
add_library(ilot_mes_client mes_client.cc)
add_library(ilot::mes_client ALIAS ilot_mes_client)
ilot_warnings(ilot_mes_client)
target_include_directories(ilot_mes_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ilot_mes_client PUBLIC ilot::proto gRPC::grpc++ absl::status absl::statusor
  absl::strings absl::str_format)
add_executable(ilot-mes-example mes_example.cc)
ilot_warnings(ilot-mes-example)
target_link_libraries(ilot-mes-example PRIVATE ilot_mes_client ilot::rpc_client ilot::util)
