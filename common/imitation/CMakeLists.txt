# scoe_imitation: the planner as a teacher (any state's optimal actions),
# the sealed train/test split of the scenario space, and behaviour cloning
# of the planner into the agent's network (issue 33, the learner's ceiling).
add_library(scoe_imitation
  expert.cc
  imitation.cc
  scenario_split.cc)
target_link_libraries(scoe_imitation PUBLIC scoe_learner scoe_base
  absl::flat_hash_map absl::flat_hash_set)
