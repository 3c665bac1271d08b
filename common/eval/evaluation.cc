#include "common/eval/evaluation.h"

#include "absl/strings/str_cat.h"
#include "common/domain/scenario.h"
#include "common/domain/solver.h"

namespace scoe {

std::vector<uint64_t> TestSet(const FactoryLayout& layout, uint64_t seed,
                              int count) {
  ScenarioSpace space(layout);
  Rng rng = Rng::Derive(seed, "test-set");
  std::vector<uint64_t> out;
  out.reserve(count);
  for (int i = 0; i < count; ++i) out.push_back(space.Sample(rng).Mask());
  return out;
}

absl::StatusOr<std::vector<int>> OptimalScores(
    const FactoryLayout& layout, const std::vector<uint64_t>& masks) {
  Solver solver(layout);
  std::vector<int> out;
  out.reserve(masks.size());
  for (uint64_t m : masks) {
    auto s = solver.OptimalScore(ScenarioFromMask(m));
    if (!s.ok()) {
      return absl::Status(
          s.status().code(),
          absl::StrCat("scenario ", FormatScenario(layout, ScenarioFromMask(m)),
                       ": ", s.status().message()));
    }
    out.push_back(*s);
  }
  return out;
}

TestResult EvaluateTestSet(const FactoryLayout& layout, nn::Network& net,
                           const std::vector<uint64_t>& masks,
                           const std::vector<int>& optimum, int batch) {
  TestResult r;
  LockstepEvaluator eval(layout, batch);
  eval.Evaluate(net, masks, &r.outcomes);
  const double n = static_cast<double>(masks.size());
  for (size_t i = 0; i < masks.size(); ++i) {
    r.mean_score += r.outcomes[i].score / n;
    r.success_rate += r.outcomes[i].success / n;
    r.mean_gap += (optimum[i] - r.outcomes[i].score) / n;
    r.mean_optimum += optimum[i] / n;
  }
  return r;
}

}  // namespace scoe
