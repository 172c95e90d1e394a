if(TARGET ilot_cspace)
  add_executable(cspace main.cc cspace_service.cc)
  ilot_warnings(cspace)
  target_link_libraries(cspace PRIVATE ilot::proto ilot::proto_convert ilot::rpc_server ilot::rpc_client ilot::cspace ilot::cspace_runs
    ilot::scenario)
endif()
