# scoe_rpc: the transport of the SCoE protocol shared by scoe-server,
# scoe-worker and the CLI (message limits, deadlines, TLS, tokens and roles, status
# conversion) and the job states' names.
add_library(scoe_rpc transport.cc tokens.cc job_state.cc)
target_link_libraries(scoe_rpc PUBLIC scoe_grpc scoe_base absl::status
  absl::statusor absl::strings absl::time)
