# Shared server and client plumbing for every service and client (not a service itself).
add_library(ilot_rpc_security src/security.cc)
add_library(ilot::rpc_security ALIAS ilot_rpc_security)
target_include_directories(ilot_rpc_security PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ilot_rpc_security PUBLIC ilot::proto gRPC::grpc++ ilot::util absl::status
                      absl::statusor absl::strings OpenSSL::Crypto)
ilot_warnings(ilot_rpc_security)

add_library(ilot_rpc_server src/server.cc)
add_library(ilot::rpc_server ALIAS ilot_rpc_server)
target_include_directories(ilot_rpc_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ilot_rpc_server PUBLIC gRPC::grpc++ gRPC::grpc++_reflection
                      prometheus-cpp::pull ilot::rpc_security ilot::util absl::status absl::statusor)
ilot_warnings(ilot_rpc_server)

add_library(ilot_rpc_client src/client.cc)
add_library(ilot::rpc_client ALIAS ilot_rpc_client)
target_include_directories(ilot_rpc_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ilot_rpc_client PUBLIC gRPC::grpc++ ilot::rpc_security absl::status)
ilot_warnings(ilot_rpc_client)

# Proto <-> common type conversions shared by services and clients (header only).
add_library(ilot_proto_convert INTERFACE)
add_library(ilot::proto_convert ALIAS ilot_proto_convert)
target_include_directories(ilot_proto_convert INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ilot_proto_convert INTERFACE ilot::proto ilot::grid)

ilot_test(NAME rpc_security_test SOURCES test/security_test.cc
          DEPS ilot::rpc_server ilot::rpc_client ilot::proto)
ilot_test(NAME rpc_limits_test SOURCES test/limits_test.cc
          DEPS ilot::rpc_server ilot::rpc_client ilot::proto ilot::scenario)
# Every unary client call sets a deadline (streams rely on keepalive): a lint over the sources.
find_program(ILOT_RPC_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
add_test(NAME rpc_deadlines_lint
         COMMAND ${ILOT_RPC_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/check_deadlines.py ${CMAKE_SOURCE_DIR})
set_tests_properties(rpc_deadlines_lint PROPERTIES LABELS script TIMEOUT 60)
ilot_test(NAME rpc_latest_stream_test SOURCES test/latest_stream_test.cc
          DEPS ilot::rpc_server ilot::rpc_client ilot::proto)
