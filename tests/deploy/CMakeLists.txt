# Tests of the deployment: the manifests checked statically, the
# docker-compose deployment really run (private dockerd), and the job across
# network namespaces. Exit code 77 means SKIPPED (the reason is in the log).
add_test(NAME deploy.manifests
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/manifests_test.py
    ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(deploy.manifests PROPERTIES LABELS manifests TIMEOUT 180)

add_test(NAME deploy.compose
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/compose_test.sh ${CMAKE_SOURCE_DIR})
# The longest tests start first (COST), so the rest of the suite runs beside
# them instead of after.
set_tests_properties(deploy.compose PROPERTIES LABELS compose TIMEOUT 1800
  SKIP_RETURN_CODE 77 COST 10000)

add_test(NAME deploy.multihost
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/multihost_test.sh ${CMAKE_BINARY_DIR}
    ${CMAKE_SOURCE_DIR})
set_tests_properties(deploy.multihost PROPERTIES LABELS multihost TIMEOUT 1200
  SKIP_RETURN_CODE 77 COST 5000)

# The chaos test (tests/deploy/chaos_test.py, docs/testing.md): a seeded
# schedule of faults against a fleet in network namespaces; every job must end
# exactly as `scoe run` of its spec. About 3 to 6 minutes on 2 cores.
add_test(NAME deploy.chaos
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/chaos_test.py
    ${CMAKE_BINARY_DIR})
set_tests_properties(deploy.chaos PROPERTIES LABELS chaos TIMEOUT 900
  SKIP_RETURN_CODE 77 COST 8000)
