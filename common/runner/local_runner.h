// A whole job in one process: `RunJob` drives a Coordinator with an
// in-process executor, the embedded default of `scoe run` (no server needed).
// The job's results directory is written by results_dir.h.
#ifndef SCOE_COMMON_RUNNER_LOCAL_RUNNER_H_
#define SCOE_COMMON_RUNNER_LOCAL_RUNNER_H_

#include <functional>
#include <memory>

#include "absl/status/statusor.h"
#include "common/evolution/coordinator.h"
#include "proto/job.pb.h"

namespace scoe {

// Called after every completed unit (from the driving thread).
using ProgressFn = std::function<void(const Coordinator&)>;

// Runs `spec` to the end on `threads` threads (evaluation units in parallel).
absl::StatusOr<std::unique_ptr<Coordinator>> RunJob(const JobSpec& spec,
                                                    int threads,
                                                    const ProgressFn& progress);

}  // namespace scoe

#endif  // SCOE_COMMON_RUNNER_LOCAL_RUNNER_H_
