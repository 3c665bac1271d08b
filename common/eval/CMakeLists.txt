# scoe_eval: greedy evaluation of an agent (lockstep evaluator, evaluation
# units), certification over the whole scenario space, the optima cache.
add_library(scoe_eval
  certify.cc
  certify_units.cc
  shared_space.cc
  episode_trace.cc
  evaluation.cc
  evaluator.cc
  failure_atlas.cc
  optima_cache.cc
  score_terms.cc)
target_link_libraries(scoe_eval PUBLIC scoe_learner scoe_base absl::time
  absl::flat_hash_map absl::flat_hash_set absl::synchronization
  Threads::Threads)
