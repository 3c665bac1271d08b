# scoe_runner: the unit runner (what a worker does with a unit), a whole job
# in one process, and the results directory.
add_library(scoe_runner unit_runner.cc local_runner.cc results_dir.cc)
target_link_libraries(scoe_runner PUBLIC scoe_evolution scoe_results)
