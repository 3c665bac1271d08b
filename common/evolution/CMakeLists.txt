# scoe_evolution: the GA, fitness functions, the coordinator of a job,
# evaluation and evaluators, suites, job specs, sweeps and certification.
add_library(scoe_evolution
  certify.cc
  optima_cache.cc
  coordinator.cc
  fitness.cc
  ga.cc
  job_spec.cc
  evaluation.cc
  evaluator.cc
  suite.cc
  sweep.cc
  sweep_results.cc)
target_link_libraries(scoe_evolution PUBLIC scoe_learner scoe_common absl::time
  absl::flat_hash_set absl::synchronization Threads::Threads)
