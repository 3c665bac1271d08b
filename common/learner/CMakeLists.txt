# scoe_learner: the DQN learner (its config, replay buffer, sum tree and
# target computations) on the domain and the network.
add_library(scoe_learner
  dqn.cc
  dqn_config.cc
  dqn_ops.cc
  replay_buffer.cc
  sum_tree.cc)
target_link_libraries(scoe_learner PUBLIC scoe_domain scoe_nn absl::time
  absl::synchronization Threads::Threads)
