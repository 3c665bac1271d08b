# scoe-server: jobs, queue/leases, model store, checkpoints, metrics, the gRPC
# services.
find_package(prometheus-cpp CONFIG REQUIRED)
add_library(scoe_server_lib hub.cc hub_jobs.cc hub_workers.cc job.cc job_store.cc
  lease_table.cc metrics.cc numerics_admission.cc services.cc sweep_scheduler.cc)
target_link_libraries(scoe_server_lib PUBLIC scoe_experiment scoe_rpc absl::synchronization
  prometheus-cpp::core)
add_executable(scoe-server server_main.cc)
target_link_libraries(scoe-server PRIVATE scoe_server_lib prometheus-cpp::pull
  gRPC::grpc++_reflection scoe_flags Threads::Threads)
