# e2e_bench drives the real services as processes over gRPC (health checks, the cell's APIs).
target_link_libraries(ilot-bench PRIVATE ilot::proto ilot::grpc_client_proto ilot::rpc_client)
