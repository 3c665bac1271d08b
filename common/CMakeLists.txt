# The core: no networking here. One folder and one library per concept, each
# on the ones before it (arrows only point down):
#   scoe_base       base/        rng, hashes, file IO, textproto, log, numbers
#   scoe_domain     domain/      the factory, scenarios, solver, rendering
#   scoe_results    results/     a results directory's file formats
#   scoe_nn         nn/          the network, its kernels, Adam, losses
#   scoe_learner    learner/     the DQN learner (on scoe_domain + scoe_nn)
#   scoe_eval       eval/        greedy evaluation, certify, the optima cache
#   scoe_imitation  imitation/   the planner as a teacher, the sealed split,
#                                behaviour cloning (on scoe_learner)
#   scoe_interop    interop/     ONNX import and export (on scoe_learner)
#   scoe_evolution  evolution/   GA, fitness, job spec, coordinator, suites
#   scoe_runner     runner/      unit runner, a whole job in one process,
#                                the results directory
#   scoe_experiment experiment/  sweeps and their results
add_subdirectory(base)
add_subdirectory(domain)
add_subdirectory(results)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt)
  add_subdirectory(nn)
endif()
add_subdirectory(learner)
add_subdirectory(eval)
add_subdirectory(imitation)
add_subdirectory(interop)
add_subdirectory(evolution)
add_subdirectory(runner)
add_subdirectory(experiment)
