# scoe_worker_lib: the worker (worker.h) and its parts: its calls to the
# server, backoff, the model cache and the unit executor. scoe-worker is its
# command line and signals.
add_library(scoe_worker_lib worker.cc worker_threads.cc server_link.cc
  backoff.cc model_cache.cc unit_executor.cc)
target_link_libraries(scoe_worker_lib PUBLIC scoe_runner scoe_rpc
  absl::synchronization Threads::Threads)
add_executable(scoe-worker worker_main.cc)
target_link_libraries(scoe-worker PRIVATE scoe_worker_lib scoe_flags)
