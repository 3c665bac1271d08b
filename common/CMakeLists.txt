# The domain, scenarios, solver, DQN, GA and coordinator: no networking here.
file(READ ${CMAKE_SOURCE_DIR}/layouts/default.textproto SCOE_DEFAULT_LAYOUT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_SOURCE_DIR}/layouts/default.textproto)
configure_file(default_layout.cc.in ${CMAKE_BINARY_DIR}/common/default_layout.cc @ONLY)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt)
  add_subdirectory(nn)
endif()

add_library(scoe_domain
  layout.cc
  scenario.cc
  smart_factory.cc
  render.cc
  solver.cc
  text_proto.cc
  ${CMAKE_BINARY_DIR}/common/default_layout.cc)
target_link_libraries(scoe_domain PUBLIC scoe_proto absl::status absl::statusor
  absl::strings absl::str_format absl::span absl::flat_hash_map absl::raw_logging_internal)

add_library(scoe_learn
  certify.cc
  optima_cache.cc
  coordinator.cc
  fitness.cc
  ga.cc
  job_spec.cc
  local_runner.cc
  dqn.cc
  dqn_config.cc
  dqn_ops.cc
  evaluation.cc
  evaluator.cc
  replay_buffer.cc
  suite.cc
  sum_tree.cc
  sweep.cc
  sweep_results.cc
  content_hash.cc)
# libcrypto for SHA-256 (content_hash.cc): Debian's libssl-dev, which gRPC
# already depends on.
find_package(OpenSSL REQUIRED)
target_link_libraries(scoe_learn PUBLIC scoe_domain scoe_nn absl::time absl::flat_hash_set
  absl::synchronization Threads::Threads OpenSSL::Crypto)
