# scoe_sim_fleet: the simulated evaluators of the load test and the capacity
# bench (sim_fleet.h), on the worker's own calls to the server. The rest of
# this folder is header-only.
if(TARGET scoe_worker_lib)
  add_library(scoe_sim_fleet sim_fleet.cc)
  target_link_libraries(scoe_sim_fleet PUBLIC scoe_worker_lib)
endif()
