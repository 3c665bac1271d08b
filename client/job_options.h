// The flags that describe a job, shared by `scoe run`, `scoe compare` and
// `scoe submit`: --preset, --config FILE, --mode, --seed and field overrides.
#ifndef SCOE_CLIENT_JOB_OPTIONS_H_
#define SCOE_CLIENT_JOB_OPTIONS_H_

#include <cstdint>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "proto/job.pb.h"

namespace scoe::cli {

struct JobOptions {
  std::string preset;  // default: standard (or the config file's)
  std::string config;
  std::string mode;
  uint64_t seed = 0;
  bool seed_set = false;
  int64_t episodes = 0;
  int mu = 0;
  int generations = 0;
  bool generations_set = false;
  double learning_rate = 0;
  std::string layout;
  int max_steps = 0;
  std::string name;

  void Add(CLI::App* cmd, bool with_mode_and_seed = true);
  // preset <- config file <- flags, resolved and validated.
  absl::StatusOr<JobSpec> Build() const;
};

// mkdir -p.
absl::Status MakeDirs(const std::string& path);

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_JOB_OPTIONS_H_
