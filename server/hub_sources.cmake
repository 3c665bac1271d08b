# The Hub (jobs, leases, checkpoints, metrics) without the gRPC services:
# server/CMakeLists.txt builds it into scoe_server_lib, tests/fuzz/ into the
# fuzz build's own scoe_fuzz_hub. One list, so a new hub file reaches both.
set(SCOE_HUB_SOURCES hub.cc hub_jobs.cc hub_workers.cc job.cc job_store.cc
  lease_table.cc metrics.cc numerics_admission.cc result_log.cc sealed_file.cc
  sweep_scheduler.cc)
list(TRANSFORM SCOE_HUB_SOURCES PREPEND ${CMAKE_SOURCE_DIR}/server/)
