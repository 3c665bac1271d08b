# The domain, the network, the learner, evolution and the in-process runner:
# no networking here. One folder and one library per concept, each on the
# ones before it:
#   scoe_domain    domain/     the factory, scenarios, solver, rendering
#   scoe_nn        nn/         the network, its kernels, Adam, losses
#   scoe_learner   learner/    the DQN learner (on scoe_domain + scoe_nn)
#   scoe_evolution evolution/  GA, fitness, coordinator, evaluation, sweeps
#   scoe_runner    runner/     a whole job in one process
# The files left at this root are shared by several of them (README.md,
# "Layout").

# SHA-256 of names (content_hash.cc): libcrypto, from Debian's libssl-dev,
# which gRPC already depends on. The other root headers are header-only.
find_package(OpenSSL REQUIRED)
add_library(scoe_common content_hash.cc)
target_link_libraries(scoe_common PUBLIC absl::strings OpenSSL::Crypto)

add_subdirectory(domain)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt)
  add_subdirectory(nn)
endif()
add_subdirectory(learner)
add_subdirectory(evolution)
add_subdirectory(runner)
