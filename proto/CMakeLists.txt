# All of proto/ilot/v1/*.proto compiled once into ilot_proto (messages + gRPC stubs), linked by
# servers and clients alike. Generated code is compiled without the project's -Werror.
file(GLOB ILOT_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ilot/v1/*.proto)
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${_gen})
set(_srcs)
foreach(p IN LISTS ILOT_PROTOS)
  get_filename_component(_name ${p} NAME_WE)
  set(_base ${_gen}/ilot/v1/${_name})
  list(APPEND _srcs ${_base}.pb.cc ${_base}.grpc.pb.cc)
  add_custom_command(
    OUTPUT ${_base}.pb.cc ${_base}.pb.h ${_base}.grpc.pb.cc ${_base}.grpc.pb.h
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${_gen}
            --grpc_out=${_gen} --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN} ${p}
    DEPENDS ${p} ${ILOT_PROTOS}
    COMMENT "protoc ${_name}.proto")
endforeach()
add_library(ilot_proto ${_srcs})
add_library(ilot::proto ALIAS ilot_proto)
target_include_directories(ilot_proto SYSTEM PUBLIC ${_gen})
target_link_libraries(ilot_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
