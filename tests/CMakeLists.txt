# scoe_test(NAME SOURCES... LIBS ...): one GoogleTest binary, discovered by ctest.
function(scoe_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}")
endfunction()

scoe_test(domain_test SOURCES
  smart_factory_test.cc scenario_test.cc solver_test.cc layout_test.cc
  LIBS scoe_domain)
# Runs the built `scoe` binary end to end ($SCOE_BIN_DIR/client/scoe).
scoe_test(cli_domain_test SOURCES cli_domain_test.cc LIBS scoe_domain)
add_dependencies(cli_domain_test scoe)

scoe_test(learn_test SOURCES
  dqn_test.cc dqn_golden_test.cc dqn_options_test.cc evaluator_test.cc ga_test.cc coordinator_test.cc
  job_spec_test.cc
  LIBS scoe_learn)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt)
  add_subdirectory(nn)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()
add_subdirectory(deploy)
