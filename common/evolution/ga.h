// The genetic operators of SPEC section 4 on scenarios: tournament parent
// selection, uniform crossover per obstacle, mutation by one cell, migration
// of fresh random valid scenarios, (mu + lambda) truncation selection with
// optional clearing by distance, and the population's diversity measures.
// Fitness is an integer, lower is fitter (harder); common/evolution/fitness.h
// computes it. All draws come from the caller's Rng, so a generation is a
// function of its inputs.
#ifndef SCOE_COMMON_EVOLUTION_GA_H_
#define SCOE_COMMON_EVOLUTION_GA_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "common/base/rng.h"
#include "common/domain/scenario.h"
#include "proto/job.pb.h"

namespace scoe {

// The Hamming distance between two scenarios' obstacle masks: how many cells
// are in one obstacle set and not the other (the symmetric difference). Two
// scenarios of n obstacles that share k cells are 2 * (n - k) apart.
inline int ScenarioDistance(uint64_t a, uint64_t b) {
  return __builtin_popcountll(a ^ b);
}

struct Diversity {
  int distinct = 0;          // distinct masks
  double mean_distance = 0;  // over all unordered pairs of members; 0 if < 2
};
Diversity MeasureDiversity(absl::Span<const uint64_t> population);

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
  // The survivor selection of a generation: SelectBest, or clearing with
  // radius r = max(config.min_distance(), config.distinct() ? 1 : 0) > 0:
  // in SelectBest order, a member survives if its distance to every member
  // that survived before it is at least r; when fewer than mu do, the
  // fittest of the rest (in the same order) fill the gap. r = 1 keeps the
  // best mu distinct masks.
  std::vector<int> SelectSurvivors(absl::Span<const uint64_t> masks,
                                   absl::Span<const int> fitness, int mu) const;
  int clearing_radius() const;

 private:
  const ScenarioSpace* space_;
  GaConfig config_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_GA_H_
