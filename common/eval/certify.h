// Exhaustive certification (`scoe certify`): the greedy agent (epsilon 0, the
// lockstep evaluator every evaluation uses) and the exact planner on every
// valid scenario of a layout, on several threads, summarised as a
// `CertifyReport` (proto/certify.proto): success rate, score and
// optimality-gap distributions with quantiles and CVaR, the truly worst
// scenarios, and where a job's hardest scenarios rank in the whole space
// (read from its results directory by common/results/results_files.h).
// Every figure is a function of the model and the layout alone: the per
// scenario results do not depend on the thread count or batch size.
#ifndef SCOE_COMMON_EVAL_CERTIFY_H_
#define SCOE_COMMON_EVAL_CERTIFY_H_

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/domain/scenario_index.h"
#include "common/eval/evaluator.h"
#include "common/nn/network.h"
#include "proto/certify.pb.h"

namespace scoe {

inline constexpr int kCertifyFormatVersion = 1;
// The optimum of a valid scenario that has no plan within max_steps.
inline constexpr int kNoPlan = std::numeric_limits<int32_t>::min();

// Called from the calling thread a few times a second while work runs:
// `stage` is "optima" or "agent", `done` of `total` scenarios finished.
using CertifyProgress =
    std::function<void(absl::string_view stage, int64_t done, int64_t total)>;

// The exact optimum of each mask (kNoPlan where no plan fits within
// max_steps), on `threads` threads. Every mask must be a valid scenario.
absl::StatusOr<std::vector<int>> SolveAll(const FactoryLayout& layout,
                                          absl::Span<const uint64_t> masks,
                                          int threads,
                                          const CertifyProgress& progress);

// One greedy episode of `net` per mask, in lockstep batches of `batch` on
// `threads` threads (each with its own copy of the network); the outcomes are
// in mask order and equal EvaluateOne's.
std::vector<EpisodeOutcome> EvaluateAll(const FactoryLayout& layout,
                                        const nn::Network& net,
                                        absl::Span<const uint64_t> masks,
                                        int threads, int batch,
                                        const CertifyProgress& progress);

// The linearly interpolated q-quantile (q in [0, 1]) of ascending `sorted`
// (see Distribution in proto/certify.proto); 0 for an empty list.
double Quantile(absl::Span<const double> sorted, double q);
// The mean of the ceil(n * fraction) lowest values of ascending `sorted`
// (at least one value); 0 for an empty list.
double LowerTailMean(absl::Span<const double> sorted, double fraction);
// The mean of the ceil(n * fraction) highest values.
double UpperTailMean(absl::Span<const double> sorted, double fraction);
// Mean, min, max, quantiles and CVaR of `values`; CVaR takes the low tail
// when `low_is_bad` (scores), the high tail otherwise (gaps).
Distribution Summarize(std::vector<double> values, bool low_is_bad);

// The success of `outcomes` (per mask) on each half of the sealed split.
SplitReport SplitOf(absl::Span<const uint64_t> masks,
                    absl::Span<const EpisodeOutcome> outcomes);

// One scenario of a report: its episode `o`, its optimum (kNoPlan: none),
// its `rank` in the space, its id when `index` (the layout's) is given.
CertifiedScenario DescribeCertified(const FactoryLayout& layout, uint64_t mask,
                                    int optimum, const EpisodeOutcome& o,
                                    int rank, const ScenarioIndex* index);

// The report over the whole space: `masks` in enumeration (canonical) order,
// `optima` and `outcomes` per mask. `worst` scenarios are listed, each with
// its scenario id when `index` (the layout's) is given.
CertifyReport BuildReport(const FactoryLayout& layout,
                          absl::Span<const uint64_t> masks,
                          absl::Span<const int> optima,
                          absl::Span<const EpisodeOutcome> outcomes, int worst,
                          const ScenarioIndex* index = nullptr);

// Where each of `hardest` falls in the certified space (the same arguments as
// BuildReport). InvalidArgument for a scenario that is not among `masks`.
absl::StatusOr<HardestCheck> CheckHardest(
    const FactoryLayout& layout, absl::Span<const uint64_t> masks,
    absl::Span<const int> optima, absl::Span<const EpisodeOutcome> outcomes,
    absl::Span<const uint64_t> hardest, const ScenarioIndex* index = nullptr);

// How many distinct `members` are in the agent's true worst 1% W (the same
// arguments as BuildReport). InvalidArgument for a member not among `masks`.
absl::StatusOr<MembersCheck> CheckMembers(
    const FactoryLayout& layout, absl::Span<const uint64_t> masks,
    absl::Span<const int> optima, absl::Span<const EpisodeOutcome> outcomes,
    absl::Span<const uint64_t> members);

// The human-readable report (what `scoe certify` prints without --json).
std::string FormatReport(const CertifyReport& report);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_CERTIFY_H_
