// The level buffers of the curricula beside the GA (`curriculum.kind` plr,
// accel, sfl; docs/coevolution.md, "Curricula"): Robust PLR's replay
// distribution (rank prioritisation with temperature mixed with staleness),
// its insertion rule, and SFL's top-T selection. Plain functions on a
// CurriculumState message (what a checkpoint holds), so the curricula
// decide when they run and every draw comes from the caller's Rng.
#ifndef SCOE_COMMON_EVOLUTION_LEVEL_BUFFER_H_
#define SCOE_COMMON_EVOLUTION_LEVEL_BUFFER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "common/base/rng.h"
#include "proto/job.pb.h"

namespace scoe {

// P(level i) = (1 - rho) P_S(i) + rho P_C(i) over `state.buffer` (Jiang et
// al. 2021, eq. 1-2): P_S(i) = h_i^(1/beta) / sum_j h_j^(1/beta) with
// h_i = 1 / rank(i), rank 1 the highest score (ties: lower index first);
// P_C(i) = (c - C_i) / sum_j (c - C_j), c = state.decisions, C_i =
// last_sampled (uniform when every level is fresh). Empty for an empty
// buffer.
std::vector<double> ReplayDistribution(const CurriculumState& state,
                                       double temperature, double staleness);
// The index whose cumulative probability first exceeds u * total, u one
// UniformDouble draw.
int SampleIndex(absl::Span<const double> p, Rng& rng);

// Index of `scenario` in the buffer, -1 if absent.
int FindLevel(const CurriculumState& state, uint64_t scenario);

// PLR's insertion with a duplicate check: a scenario already in the buffer
// gets the new score (and max_return = max(old, `ret`)); otherwise it is
// appended while the buffer holds fewer than `capacity`, or replaces the
// lowest-scoring level (the first of equals) if its score is strictly
// higher. A new level is stamped last_sampled = `stamp`. Returns whether the
// buffer holds it afterwards.
bool InsertLevel(CurriculumState* state, int capacity, uint64_t scenario,
                 double score, double ret, int64_t stamp);

// SFL: the `keep` highest-scoring distinct scenarios (ties: first sampled
// first), in that order.
std::vector<CurriculumLevel> TopLevels(absl::Span<const uint64_t> scenarios,
                                       absl::Span<const double> scores,
                                       int keep);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_LEVEL_BUFFER_H_
