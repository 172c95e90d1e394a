# ilot-bench load: the cell as processes (tests/service_process.h), the MES client library.
target_include_directories(ilot-bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(ilot-bench PRIVATE ilot::mes_client ilot::rpc_client ilot::grpc_client_proto
                      ilot::proto)
