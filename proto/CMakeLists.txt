# Protos compiled once into libraries shared by servers and clients. Generated code is compiled
# without the project's -Werror.
#   ilot_proto       proto/ilot/v1/*.proto: every ilot API
#   ilot_grpc_client_proto  proto/grpc/...: standard health + reflection, CLIENT side only (servers
#                    get both from gRPC itself; linking these into a server would clash)
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${_gen})

function(ilot_proto_library target alias)
  set(_srcs)
  foreach(p IN LISTS ARGN)
    file(RELATIVE_PATH _rel ${CMAKE_CURRENT_SOURCE_DIR} ${p})
    string(REGEX REPLACE "\\.proto$" "" _base ${_rel})
    set(_out ${_gen}/${_base})
    list(APPEND _srcs ${_out}.pb.cc ${_out}.grpc.pb.cc)
    add_custom_command(
      OUTPUT ${_out}.pb.cc ${_out}.pb.h ${_out}.grpc.pb.cc ${_out}.grpc.pb.h
      COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${_gen}
              --grpc_out=${_gen} --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN} ${p}
      DEPENDS ${ARGN}
      COMMENT "protoc ${_rel}")
  endforeach()
  add_library(${target} ${_srcs})
  add_library(${alias} ALIAS ${target})
  target_include_directories(${target} SYSTEM PUBLIC ${_gen})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf gRPC::grpc++)
endfunction()

file(GLOB ILOT_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ilot/v1/*.proto)
ilot_proto_library(ilot_proto ilot::proto ${ILOT_PROTOS})
ilot_proto_library(ilot_grpc_client_proto ilot::grpc_client_proto
  ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/grpc/reflection/v1alpha/reflection.proto)
