# scoe_test(NAME SOURCES... LIBS ...): one GoogleTest binary, discovered by ctest.
function(scoe_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR}")
endfunction()

# One binary per folder, mirroring common/ (and the binaries' command lines
# in client/); shared gtest-free helpers are in testing/.
scoe_test(base_test SOURCES base/fnv1a_test.cc base/file_io_test.cc
  base/clock_test.cc LIBS scoe_base)
scoe_test(domain_test SOURCES
  domain/smart_factory_test.cc domain/scenario_test.cc domain/solver_test.cc
  domain/layout_test.cc domain/scenario_index_test.cc domain/render_test.cc
  domain/scenario_index_cache_test.cc LIBS scoe_domain)
scoe_test(learner_test SOURCES
  learner/dqn_test.cc learner/dqn_golden_test.cc learner/dqn_options_test.cc
  learner/loop_rule_test.cc learner/munchausen_test.cc
  learner/qr_dqn_test.cc
  LIBS scoe_runner)
# The planner as a teacher, the sealed split and behaviour cloning.
scoe_test(imitation_test SOURCES imitation/expert_test.cc
  imitation/imitation_test.cc LIBS scoe_imitation scoe_eval)
scoe_test(eval_test SOURCES eval/evaluator_test.cc eval/certify_test.cc
  eval/score_terms_test.cc eval/episode_trace_test.cc LIBS scoe_runner)
scoe_test(runner_test SOURCES runner/local_runner_test.cc
  runner/unit_runner_test.cc LIBS scoe_runner)
scoe_test(evolution_test SOURCES
  evolution/ga_test.cc evolution/coordinator_test.cc evolution/fitness_test.cc
  evolution/job_spec_test.cc evolution/scores_test.cc evolution/level_buffer_test.cc
  evolution/certify_phase_test.cc evolution/audit_test.cc
  evolution/unit_check_test.cc evolution/levels_test.cc
  evolution/ga_curriculum_test.cc evolution/random_curriculum_test.cc
  evolution/plr_curriculum_test.cc evolution/sfl_curriculum_test.cc
  evolution/split_test.cc evolution/counterexample_curriculum_test.cc
  LIBS scoe_runner)
scoe_test(experiment_test SOURCES experiment/sweep_test.cc LIBS scoe_experiment)
# rpc/ (scoe_rpc): the tokens file's and the secret files' rules.
scoe_test(rpc_test SOURCES rpc/tokens_test.cc LIBS scoe_rpc)
scoe_test(results_test SOURCES results/results_files_test.cc LIBS scoe_results)
# The two tests that read the shipped files (layouts/, sweeps/) from the
# source tree; only they see its path, so no other object depends on where
# the tree is checked out.
foreach(t domain_test experiment_test)
  target_compile_definitions(${t} PRIVATE SCOE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()

# The built binaries end to end ($SCOE_BIN_DIR/client/scoe, ...).
scoe_test(cli_domain_test SOURCES client/cli_domain_test.cc LIBS scoe_domain)
add_dependencies(cli_domain_test scoe)
# `scoe certify` end to end on a small layout.
scoe_test(cli_certify_test SOURCES client/cli_certify_test.cc LIBS scoe_eval)
add_dependencies(cli_certify_test scoe)
# `scoe imitate` and `scoe certify-split` end to end on a small layout.
scoe_test(cli_imitate_test SOURCES client/cli_imitate_test.cc
  LIBS scoe_imitation scoe_base)
add_dependencies(cli_imitate_test scoe)
# Every numeric flag of scoe, scoe-server and scoe-worker, run as processes.
scoe_test(cli_flags_test SOURCES client/cli_flags_test.cc LIBS absl::strings absl::str_format)
add_dependencies(cli_flags_test scoe)
foreach(bin scoe-server scoe-worker)
  if(TARGET ${bin})
    add_dependencies(cli_flags_test ${bin})
  endif()
endforeach()

# The server's Hub in process (its numerics guard), and its parts alone: the
# numerics admission rule, the lease table, the sweep scheduler's queue rule
# and starter, the job store.
if(TARGET scoe_server_lib)
  scoe_test(hub_test SOURCES server/hub_test.cc LIBS scoe_server_lib)
  scoe_test(hub_parts_test SOURCES server/numerics_admission_test.cc
    server/lease_table_test.cc server/sweep_scheduler_test.cc
    server/job_store_test.cc server/result_log_test.cc LIBS scoe_server_lib)
  # The Lab's HTTP layer and JSON API (server/lab/).
  scoe_test(lab_test SOURCES server/lab_test.cc LIBS scoe_lab scoe_runner)
  # The gRPC server over loopback: every rpc with every role (and the token
  # files' rules), and bad input on the wire (oversized and malformed
  # messages, unknown ids, mismatched results) leaving every job unchanged.
  scoe_test(rpc_server_test SOURCES server/rpc_roles_test.cc
    server/rpc_input_test.cc LIBS scoe_server_lib)
endif()
# The worker library (worker/) in process: a learner and an evaluator Worker
# against a real Hub and gRPC server on loopback.
if(TARGET scoe_server_lib AND TARGET scoe_worker_lib)
  scoe_test(worker_test SOURCES worker/worker_test.cc
    LIBS scoe_worker_lib scoe_server_lib)
  # Certify as a job of the service: uploads, an evaluator Worker, refusals
  # and a restart against a real Hub, compared with local certify.
  scoe_test(certify_job_test SOURCES server/certify_job_test.cc
    LIBS scoe_worker_lib scoe_server_lib scoe_interop)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt)
  add_subdirectory(nn)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()

# The `fuzz` label: builds the libFuzzer targets with clang under ASan + UBSan
# in <build>/fuzz (tests/fuzz/run_fuzz.sh), then runs each on its seed
# corpus for SCOE_FUZZ_SECONDS.
set(SCOE_FUZZ_SECONDS 25 CACHE STRING "Seconds each fuzz target runs in ctest")
set(SCOE_FUZZ_TARGETS scenario actions layout job_spec suite model learner_state hub
  sweep hardest optima_cache unit_check onnx)
set(fuzz_driver ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh)
add_test(NAME fuzz_build
  COMMAND ${fuzz_driver} build ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz)
set_tests_properties(fuzz_build PROPERTIES LABELS fuzz FIXTURES_SETUP fuzz_built
  TIMEOUT 1500)
foreach(t ${SCOE_FUZZ_TARGETS})
  add_test(NAME fuzz_${t}
    COMMAND ${fuzz_driver} run ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz ${t}
      ${SCOE_FUZZ_SECONDS})
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz FIXTURES_REQUIRED fuzz_built
    TIMEOUT 300)
endforeach()
add_subdirectory(deploy)
add_subdirectory(browser)

# ONNX import and export (common/interop/).
scoe_test(interop_test SOURCES interop/onnx_test.cc LIBS scoe_interop scoe_eval)
# `scoe export` and the --onnx agents end to end.
scoe_test(cli_onnx_test SOURCES client/cli_onnx_test.cc LIBS scoe_base scoe_proto)
add_dependencies(cli_onnx_test scoe)
