// The genetic operators of SPEC section 4 on scenarios: tournament parent
// selection, uniform crossover per obstacle, mutation by one cell, migration
// of fresh random valid scenarios, and (mu + lambda) truncation selection.
// Fitness is the greedy agent's score; lower is fitter (harder). All draws come
// from the caller's Rng, so a generation is a function of its inputs.
#ifndef SCOE_COMMON_GA_H_
#define SCOE_COMMON_GA_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "common/rng.h"
#include "common/scenario.h"
#include "proto/job.pb.h"

namespace scoe {

class GeneticOps {
 public:
  // `config` must be resolved (every field set).
  GeneticOps(const ScenarioSpace& space, const GaConfig& config);

  // Index of the fittest (lowest) of `tournament` members drawn with
  // replacement; ties go to the earliest draw.
  int Tournament(absl::Span<const int> fitness, Rng& rng) const;
  // Each obstacle slot i of the child comes from a or b with probability 1/2.
  // The result may be invalid (e.g. two obstacles on one cell).
  Scenario Crossover(const Scenario& a, const Scenario& b, Rng& rng) const;
  // Moves one random obstacle one cell in a random direction; keeps the move
  // only if the result is a valid scenario. Returns whether it moved.
  bool Mutate(Scenario& s, Rng& rng) const;
  // lambda valid children of `population` (invalid ones are redrawn), each
  // mutated with probability mutation_rate. Canonical masks.
  std::vector<uint64_t> Breed(absl::Span<const uint64_t> population,
                              absl::Span<const int> fitness, Rng& rng) const;
  // round(migration_rate * mu) random valid scenarios.
  std::vector<uint64_t> Migrants(Rng& rng) const;
  int num_migrants() const;
  // Indices of the mu fittest of `fitness` (stable: earlier wins ties).
  std::vector<int> SelectBest(absl::Span<const int> fitness, int mu) const;
  // The survivor selection of a generation: SelectBest, or with
  // config.distinct() the best mu distinct masks (stable), topped up with the
  // best duplicates when fewer than mu are distinct.
  std::vector<int> SelectSurvivors(absl::Span<const uint64_t> masks,
                                   absl::Span<const int> fitness, int mu) const;

 private:
  const ScenarioSpace* space_;
  GaConfig config_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_GA_H_
