// The results directory of a job, the same layout whether `scoe run` wrote
// it or `scoe results` fetched it from a server: spec.textproto (resolved),
// curve.csv, train.csv, hardest.csv and hardest.txt, rounds.csv and
// suite.textproto (SCoE mode), model.pb, learner.pb, summary.txt; with
// eval.audit_every, audit.csv, population.csv (GA jobs) and worst1.csv (SCoE
// jobs that certify); for a job of mode certify, certify.pb (its
// CertifyReport with the failure atlas).
#ifndef SCOE_COMMON_RUNNER_RESULTS_DIR_H_
#define SCOE_COMMON_RUNNER_RESULTS_DIR_H_

#include <string>

#include "absl/status/status.h"
#include "common/evolution/coordinator.h"

namespace scoe {

// Writes `job`'s results into `dir` (created if missing).
absl::Status WriteResults(const Coordinator& job, const std::string& dir);

}  // namespace scoe

#endif  // SCOE_COMMON_RUNNER_RESULTS_DIR_H_
