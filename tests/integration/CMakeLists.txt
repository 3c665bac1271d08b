# Multi-process tests of the distributed system: real scoe-server,
# scoe-worker and scoe processes on loopback ($SCOE_BIN_DIR), each test bounded
# in time. `ctest -R integration` runs them.
add_executable(integration_test distributed_test.cc)
target_link_libraries(integration_test PRIVATE scoe_rpc scoe_domain GTest::gtest GTest::gtest_main)
add_dependencies(integration_test scoe scoe-server scoe-worker)
gtest_discover_tests(integration_test TEST_PREFIX "integration." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 120)

# Sweeps (docs/sweeps.md): `scoe sweep run` and a sweep on a real server
# with two learners, against `scoe run` of every job. Longer than the others
# (four reference jobs, then the sweep twice over).
add_executable(sweep_integration_test sweep_test.cc)
target_link_libraries(sweep_integration_test PRIVATE scoe_rpc scoe_domain GTest::gtest GTest::gtest_main)
add_dependencies(sweep_integration_test scoe scoe-server scoe-worker)
gtest_discover_tests(sweep_integration_test TEST_PREFIX "integration." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 300)

# The load test (label `load`): 64 evaluator connections in this process
# against a real server and learner, about 1,700 small units.
add_executable(load_test load_test.cc)
target_link_libraries(load_test PRIVATE scoe_sim_fleet GTest::gtest GTest::gtest_main)
add_dependencies(load_test scoe scoe-server scoe-worker)
gtest_discover_tests(load_test TEST_PREFIX "load." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 300 LABELS load)

# Durability (docs/distributed.md): a full disk mid-job on a small tmpfs
# (label `disk`: mounting needs root, as in CI; skipped, saying why,
# otherwise) and a restart with damaged checkpoints and metas.
add_executable(durability_test durability_test.cc)
target_link_libraries(durability_test PRIVATE scoe_rpc GTest::gtest GTest::gtest_main)
add_dependencies(durability_test scoe scoe-server scoe-worker)
gtest_discover_tests(durability_test TEST_PREFIX "integration." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 400 LABELS disk)

# `scoe certify --server` (docs/distributed.md, "Certify as a job") against
# local `scoe certify` of the same file, with a server and one evaluator.
add_executable(certify_integration_test certify_cli_test.cc)
target_link_libraries(certify_integration_test PRIVATE scoe_rpc scoe_interop scoe_evolution
  GTest::gtest GTest::gtest_main)
add_dependencies(certify_integration_test scoe scoe-server scoe-worker)
gtest_discover_tests(certify_integration_test TEST_PREFIX "integration.certify." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}" TIMEOUT 300)
