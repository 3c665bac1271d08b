# Unit tests of common/nn: per-layer and whole-network gradient checks, Adam,
# the loss, batching and config validation.
foreach(name adam_test kernels_test layers_test loss_test network_test)
  add_executable(nn_${name} ${name}.cc)
  target_link_libraries(nn_${name} PRIVATE scoe_nn GTest::gtest_main GTest::gmock)
  gtest_discover_tests(nn_${name})
endforeach()

# Native and portable builds give byte-identical `scoe run --preset quick`
# results (builds the portable `scoe` under portable/ on first run, as the
# image builds it: a unity build; about 2 minutes).
add_test(NAME nn_native_vs_portable
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/native_vs_portable_test.sh
          ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/portable)
set_tests_properties(nn_native_vs_portable PROPERTIES TIMEOUT 1800)
