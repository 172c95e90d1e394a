# Integration tests: services started as real processes on loopback, driven through gRPC.
file(GLOB _itests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_itest.cc)
foreach(src IN LISTS _itests)
  get_filename_component(_name ${src} NAME_WE)
  ilot_test(NAME ${_name} SOURCES ${src} DEPS ilot::proto ilot::grpc_client_proto ilot::rpc_client ilot::util ilot::lut LABELS integration)
  target_compile_definitions(${_name} PRIVATE ILOT_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
endforeach()
