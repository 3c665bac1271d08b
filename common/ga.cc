#include "common/ga.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/container/flat_hash_set.h"

namespace scoe {

GeneticOps::GeneticOps(const ScenarioSpace& space, const GaConfig& config)
    : space_(&space), config_(config) {}

int GeneticOps::Tournament(absl::Span<const int> fitness, Rng& rng) const {
  const int n = static_cast<int>(fitness.size());
  int best = static_cast<int>(rng.Uniform(n));
  for (int k = 1; k < config_.tournament(); ++k) {
    const int c = static_cast<int>(rng.Uniform(n));
    if (fitness[c] < fitness[best]) best = c;
  }
  return best;
}

Scenario GeneticOps::Crossover(const Scenario& a, const Scenario& b,
                               Rng& rng) const {
  Scenario child = a;
  const uint64_t bits = rng.Next();
  for (int i = 0; i < a.size; ++i) {
    if ((bits >> i) & 1) child.cells[i] = b.cells[i];
  }
  return child;
}

bool GeneticOps::Mutate(Scenario& s, Rng& rng) const {
  if (s.size == 0) return false;
  const FactoryLayout& l = space_->layout();
  const int i = static_cast<int>(rng.Uniform(s.size));
  const int dir = static_cast<int>(rng.Uniform(4));
  const int n = l.neighbour[s.cells[i]][dir];
  if (n < 0) return false;
  Scenario moved = s;
  moved.cells[i] = static_cast<uint8_t>(n);
  if (!space_->IsValid(moved)) return false;
  s = moved.Canonical();
  return true;
}

std::vector<uint64_t> GeneticOps::Breed(absl::Span<const uint64_t> population,
                                        absl::Span<const int> fitness,
                                        Rng& rng) const {
  std::vector<uint64_t> children;
  children.reserve(config_.lambda());
  while (static_cast<int>(children.size()) < config_.lambda()) {
    const Scenario a = ScenarioFromMask(population[Tournament(fitness, rng)]);
    const Scenario b = ScenarioFromMask(population[Tournament(fitness, rng)]);
    Scenario child = Crossover(a, b, rng);
    if (!space_->IsValid(child)) continue;  // discarded and redrawn
    child = child.Canonical();
    if (rng.Bernoulli(config_.mutation_rate())) Mutate(child, rng);
    children.push_back(child.Mask());
  }
  return children;
}

int GeneticOps::num_migrants() const {
  return static_cast<int>(std::lround(config_.migration_rate() * config_.mu()));
}

std::vector<uint64_t> GeneticOps::Migrants(Rng& rng) const {
  std::vector<uint64_t> out;
  for (int i = 0; i < num_migrants(); ++i)
    out.push_back(space_->Sample(rng).Mask());
  return out;
}

std::vector<int> GeneticOps::SelectBest(absl::Span<const int> fitness,
                                        int mu) const {
  std::vector<int> idx(fitness.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(),
                   [&](int x, int y) { return fitness[x] < fitness[y]; });
  idx.resize(std::min<size_t>(idx.size(), mu));
  return idx;
}

}  // namespace scoe

namespace scoe {

std::vector<int> GeneticOps::SelectSurvivors(absl::Span<const uint64_t> masks,
                                             absl::Span<const int> fitness,
                                             int mu) const {
  if (!config_.distinct()) return SelectBest(fitness, mu);
  const std::vector<int> order =
      SelectBest(fitness, static_cast<int>(fitness.size()));
  std::vector<int> out, duplicates;
  absl::flat_hash_set<uint64_t> seen;
  for (int i : order) {
    if (static_cast<int>(out.size()) >= mu) break;
    if (seen.insert(masks[i]).second) {
      out.push_back(i);
    } else {
      duplicates.push_back(i);
    }
  }
  for (size_t k = 0; k < duplicates.size() && static_cast<int>(out.size()) < mu;
       ++k) {
    out.push_back(duplicates[k]);
  }
  return out;
}

}  // namespace scoe
