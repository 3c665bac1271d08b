# scoe_runner: a whole job (learner, evaluators, coordinator) in one process.
add_library(scoe_runner local_runner.cc)
target_link_libraries(scoe_runner PUBLIC scoe_evolution)
