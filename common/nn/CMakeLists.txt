# scoe_nn: the DQN's network, Adam and loss on Eigen (float32, one thread).
add_library(scoe_nn
  adam.cc
  gemm.cc
  layers.cc
  loss.cc
  network.cc
)
target_link_libraries(scoe_nn PUBLIC
  Eigen3::Eigen
  absl::status
  absl::statusor
  absl::span
  absl::strings
  absl::raw_logging_internal
)
