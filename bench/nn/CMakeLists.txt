# nn_bench: single-thread micro-benchmarks of common/nn (see nn_bench.cc).
add_executable(nn_bench nn_bench.cc)
target_link_libraries(nn_bench PRIVATE scoe_nn benchmark::benchmark)
