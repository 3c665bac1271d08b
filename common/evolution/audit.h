// The statistics of the audit (eval.audit_every; docs/coevolution.md, "The
// audit"): how well an approximate curriculum score ranks a set of scenarios
// the way exact regret does. Pure functions of two equally long lists of
// values, one per scenario, in a fixed order.
#ifndef SCOE_COMMON_EVOLUTION_AUDIT_H_
#define SCOE_COMMON_EVOLUTION_AUDIT_H_

#include <vector>

#include "absl/types/span.h"

namespace scoe {

// 1-based ranks of `v` in ascending order, tied values sharing the mean of
// the ranks they span ({3, 1, 3} -> {2.5, 1, 2.5}).
std::vector<double> AverageRanks(absl::Span<const double> v);

// Spearman's rho of `a` and `b`: the Pearson correlation of their average
// ranks. NaN when it is undefined: fewer than two values, or either side
// constant.
double Spearman(absl::Span<const double> a, absl::Span<const double> b);

// k for a set of `n` scenarios: max(1, ceil(share * n)), at most n (0 for an
// empty set).
int TopK(int n, double share);

// |top_k(a) & top_k(b)| / k, top_k the k highest values. Ties at the cut are
// shared: with g values above the cut and m equal to it of which r = k - g
// are needed, each of the m is in the top k with weight r / m, and the
// overlap is sum_i w_a(i) w_b(i) / k, the expected overlap when each side
// breaks its ties uniformly at random (independently). So the value does not
// depend on the order of the scenarios. 0 when k is 0.
double TopOverlap(absl::Span<const double> a, absl::Span<const double> b,
                  int k);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_AUDIT_H_
