// The failure atlas of a certification (proto/certify.proto FailureAtlas):
// how many scenarios the agent fails, a per-cell count of the obstacles of
// the failed scenarios (the heat map the Lab draws), and the lowest-scoring
// failures played again one by one (episode_trace.h) to find where each one
// loops. Computed where a certification reduces (a job's certify phase),
// from the outcomes it already has: one pass over the space plus `worst`
// traced episodes, so the bound is the caller's `worst`.
#ifndef SCOE_COMMON_EVAL_FAILURE_ATLAS_H_
#define SCOE_COMMON_EVAL_FAILURE_ATLAS_H_

#include <cstdint>

#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/eval/evaluator.h"
#include "common/nn/network.h"
#include "proto/certify.pb.h"

namespace scoe {

// The atlas a job keeps of each certification: its worst failures drawn.
inline constexpr int kAtlasWorst = 24;

// `masks` (the whole space in canonical order, so that a scenario's id is its
// position), `optima` and `outcomes` as for BuildReport (certify.h); `net` is
// the certified agent (its greedy episodes on the worst failures are played
// again; they equal the certified outcomes). At most `worst` failures are
// listed, lowest score first, equal scores in mask order.
FailureAtlas BuildFailureAtlas(const FactoryLayout& layout, nn::Network& net,
                               absl::Span<const uint64_t> masks,
                               absl::Span<const int> optima,
                               absl::Span<const EpisodeOutcome> outcomes,
                               int worst);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_FAILURE_ATLAS_H_
