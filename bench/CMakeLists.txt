add_executable(domain_bench domain_bench.cc)
target_link_libraries(domain_bench PRIVATE scoe_domain benchmark::benchmark)

add_executable(eval_bench eval_bench.cc)
target_link_libraries(eval_bench PRIVATE scoe_evolution benchmark::benchmark)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt)
  add_subdirectory(nn)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server_bench.cc AND TARGET scoe-server)
  add_executable(server_bench server_bench.cc)
  target_link_libraries(server_bench PRIVATE scoe_runner scoe_rpc)
  target_compile_definitions(server_bench PRIVATE SCOE_BENCH_BIN_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(server_bench scoe-server scoe-worker)
endif()
if(TARGET scoe-server)
  add_executable(certify_bench certify_bench.cc)
  target_link_libraries(certify_bench PRIVATE scoe_runner scoe_rpc)
  target_compile_definitions(certify_bench PRIVATE SCOE_BENCH_BIN_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(certify_bench scoe-server scoe-worker)
endif()
if(TARGET scoe_server_lib)
  # The cost of the directory fsync and of the sealed, two-deep checkpoint
  # (docs/distributed.md, "Durability").
  add_executable(durability_bench durability_bench.cc)
  target_link_libraries(durability_bench PRIVATE scoe_server_lib)
endif()
# The capacity bench (bench/capacity_bench.cc): a real server and learner, a
# simulated fleet of evaluators answering from a recording. Its --quick mode
# is a ctest (under a minute), so that the bench and its check that every job
# ends byte-identical to `scoe run` keep working.
if(TARGET scoe-server)
  add_executable(capacity_bench capacity_bench.cc)
  target_link_libraries(capacity_bench PRIVATE scoe_runner scoe_rpc)
  target_compile_definitions(capacity_bench PRIVATE SCOE_BENCH_BIN_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(capacity_bench scoe scoe-server scoe-worker)
  if(SCOE_BUILD_TESTS)
    add_test(NAME capacity_bench_quick COMMAND capacity_bench --quick)
    set_tests_properties(capacity_bench_quick PROPERTIES TIMEOUT 180
      ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}")
  endif()
endif()
# `scoe certify --onnx` against `--model` on the same model (docs/onnx.md).
add_executable(onnx_certify_bench onnx_certify_bench.cc)
target_link_libraries(onnx_certify_bench PRIVATE scoe_interop scoe_eval)
