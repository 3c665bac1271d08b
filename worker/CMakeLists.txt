# scoe-worker: the learner and evaluator pull loops.
add_executable(scoe-worker worker_main.cc)
target_link_libraries(scoe-worker PRIVATE scoe_runner scoe_rpc scoe_flags
  absl::synchronization Threads::Threads)
