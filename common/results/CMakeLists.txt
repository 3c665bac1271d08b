# scoe_results: the files of a job's results directory as files (names,
# hardest.csv, the CSVs of scenarios, summary.txt), written and parsed in one
# place: below scoe_eval and scoe_runner, which both read or write them.
add_library(scoe_results results_files.cc)
target_link_libraries(scoe_results PUBLIC scoe_domain scoe_base absl::status
  absl::statusor absl::strings absl::str_format absl::span)
