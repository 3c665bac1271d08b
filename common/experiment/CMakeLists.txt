# scoe_experiment: sweeps (many jobs from one file) and their results; above
# the runner, used by the CLI and the server.
add_library(scoe_experiment sweep.cc sweep_results.cc)
target_link_libraries(scoe_experiment PUBLIC scoe_runner)
