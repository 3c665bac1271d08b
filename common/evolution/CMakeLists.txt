# scoe_evolution: the GA, fitness functions, job specs, the coordinator of a
# job and suites of hard scenarios.
add_library(scoe_evolution
  audit.cc
  coordinator.cc
  coordinator_audit.cc
  coordinator_curricula.cc
  curriculum.cc
  fitness.cc
  ga.cc
  job_spec.cc
  scores.cc
  suite.cc)
target_link_libraries(scoe_evolution PUBLIC scoe_eval scoe_learner scoe_base
  absl::time absl::flat_hash_set absl::synchronization Threads::Threads)
