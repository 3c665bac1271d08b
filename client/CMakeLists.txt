add_executable(scoe scoe_main.cc cli_common.cc domain_commands.cc learn_commands.cc run_commands.cc job_options.cc suite_commands.cc
  certify_commands.cc export_commands.cc remote_commands.cc remote.cc sweep_commands.cc
  imitate_commands.cc)
target_link_libraries(scoe PRIVATE scoe_experiment scoe_interop scoe_rpc scoe_flags
  scoe_imitation)
