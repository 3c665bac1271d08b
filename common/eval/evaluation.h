// The evaluation protocol's building blocks (SPEC section 6): the fixed test
// set drawn from its own seed, the exact optima, and the greedy agent's mean
// score, success rate and optimality gap on it.
#ifndef SCOE_COMMON_EVAL_EVALUATION_H_
#define SCOE_COMMON_EVAL_EVALUATION_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/domain/layout.h"
#include "common/eval/evaluator.h"
#include "common/nn/network.h"

namespace scoe {

// `count` valid scenarios drawn uniformly (with repetition) from the stream
// "test-set" of `seed`; the same for every agent compared.
std::vector<uint64_t> TestSet(const FactoryLayout& layout, uint64_t seed,
                              int count);

// The exact optimal score of each scenario; the error names the first
// scenario without one.
absl::StatusOr<std::vector<int>> OptimalScores(
    const FactoryLayout& layout, const std::vector<uint64_t>& masks);

struct TestResult {
  double mean_score = 0;
  double success_rate = 0;
  double mean_gap = 0;  // mean of (optimal score - score)
  double mean_optimum = 0;
  std::vector<EpisodeOutcome> outcomes;
};

TestResult EvaluateTestSet(const FactoryLayout& layout, nn::Network& net,
                           const std::vector<uint64_t>& masks,
                           const std::vector<int>& optimum, int batch = 500);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_EVALUATION_H_
