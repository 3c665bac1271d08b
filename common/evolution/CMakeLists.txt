# scoe_evolution: the levels interface and the factory's levels, the GA,
# fitness functions, job specs, the coordinator of a job with its phases,
# the curricula, and suites of hard scenarios.
add_library(scoe_evolution
  accel_curriculum.cc
  audit.cc
  audit_phase.cc
  buffer_curriculum.cc
  certify_phase.cc
  coordinator.cc
  counterexample_curriculum.cc
  curriculum_registry.cc
  eval_cache.cc
  factory_levels.cc
  fitness.cc
  ga.cc
  ga_curriculum.cc
  job_phases.cc
  job_spec.cc
  job_state.cc
  level_buffer.cc
  plr_curriculum.cc
  random_curriculum.cc
  scores.cc
  sfl_curriculum.cc
  suite.cc
  unit_check.cc)
target_link_libraries(scoe_evolution PUBLIC scoe_eval scoe_learner scoe_base
  absl::time absl::flat_hash_set)
