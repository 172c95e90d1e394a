add_executable(lut-job main.cc lut_job_service.cc job_manager.cc)
ilot_warnings(lut-job)
target_link_libraries(lut-job PRIVATE ilot::proto ilot::proto_convert ilot::rpc_server ilot::rpc_client ilot::lut)
add_dependencies(lut-job ilotctl)  # the shard worker
