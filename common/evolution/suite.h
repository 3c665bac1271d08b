// Test suites of scenarios (SPEC section 7): built from a job's hardest
// scenarios, run against any model with a pass/fail verdict per case
// (pass = the greedy agent finishes within max_steps), reported as JUnit XML,
// the format CI systems read.
#ifndef SCOE_COMMON_EVOLUTION_SUITE_H_
#define SCOE_COMMON_EVOLUTION_SUITE_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/domain/scenario_index.h"
#include "common/eval/evaluator.h"
#include "common/evolution/coordinator.h"
#include "proto/dqn.pb.h"
#include "proto/suite.pb.h"

namespace scoe {

inline constexpr int kSuiteFormatVersion = 1;

// The job's hardest scenarios as a suite (empty for random-mode jobs), each
// case with its scenario id from `index` (the job layout's; when null, one is
// built here unless there are no cases; ids are left out for a space too
// large to number).
absl::StatusOr<TestSuite> SuiteFromJob(const Coordinator& job,
                                       const ScenarioIndex* index = nullptr);

struct SuiteCaseResult {
  std::string scenario;
  EpisodeOutcome outcome;
  int optimum = 0;
};

// Checks the suite (format version, layout equal to the model's, every case a
// valid scenario whose id, if given, is its scenario id in that layout) and
// plays every case greedily.
absl::StatusOr<std::vector<SuiteCaseResult>> RunSuite(const TestSuite& suite,
                                                      const Model& model);

std::string JUnitReport(const TestSuite& suite,
                        const std::vector<SuiteCaseResult>& results);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_SUITE_H_
