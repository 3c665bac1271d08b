// The flags that describe a job, shared by `scoe run`, `scoe compare` and
// `scoe submit`: --preset, --config FILE, --mode, --seed and field overrides.
#ifndef SCOE_CLIENT_JOB_OPTIONS_H_
#define SCOE_CLIENT_JOB_OPTIONS_H_

#include <cstdint>
#include <optional>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "common/base/file_io.h"
#include "proto/job.pb.h"

namespace scoe::cli {

struct JobOptions {
  std::string preset;  // default: standard (or the config file's)
  std::string config;
  std::string mode;
  // Numeric overrides: std::nullopt when the flag is not given (the preset's
  // or the config file's value stands).
  std::optional<uint64_t> seed;
  std::optional<int64_t> episodes;
  std::optional<int> mu;
  std::optional<int> generations;
  std::optional<double> learning_rate;
  std::string loop_rule;        // dqn.loop_rule; empty: not given
  std::string fitness;          // ga.fitness; empty: not given
  std::string curriculum_kind;  // curriculum.kind; empty: not given
  std::string score;            // curriculum.score; empty: not given
  std::optional<double> replay_fraction;
  std::optional<int> min_distance;
  std::optional<int> certify_every;  // eval.certify_every
  std::optional<int> audit_every;    // eval.audit_every
  bool sealed_split = false;         // eval.sealed_split
  std::string layout;
  std::optional<int> max_steps;
  std::string name;

  void Add(CLI::App* cmd, bool with_mode_and_seed = true);
  // preset <- config file <- flags, resolved and validated.
  absl::StatusOr<JobSpec> Build() const;
};

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_JOB_OPTIONS_H_
