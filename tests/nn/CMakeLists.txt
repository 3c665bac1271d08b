# Unit tests of common/nn: per-layer and whole-network gradient checks, Adam,
# the loss, batching and config validation.
foreach(name adam_test kernels_test layers_test loss_test network_test)
  add_executable(nn_${name} ${name}.cc)
  target_link_libraries(nn_${name} PRIVATE scoe_nn GTest::gtest_main GTest::gmock)
  gtest_discover_tests(nn_${name})
endforeach()
