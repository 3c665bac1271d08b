# scoe-server: jobs, queue/leases, model store, checkpoints, the gRPC services.
add_library(scoe_server_lib hub.cc services.cc metrics_http.cc)
target_link_libraries(scoe_server_lib PUBLIC scoe_learn scoe_grpc absl::synchronization)
add_executable(scoe-server server_main.cc)
target_link_libraries(scoe-server PRIVATE scoe_server_lib CLI11::CLI11 Threads::Threads)
