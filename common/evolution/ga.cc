#include "common/evolution/ga.h"

#include <algorithm>
#include <array>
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

Diversity MeasureDiversity(absl::Span<const uint64_t> population) {
  Diversity d;
  d.distinct = static_cast<int>(
      absl::flat_hash_set<uint64_t>(population.begin(), population.end())
          .size());
  const size_t n = population.size();
  if (n < 2) return d;
  // The distance adds one per cell that exactly one of the pair has, so the
  // sum over pairs is, per cell, (members with it) * (members without it):
  // O(n) instead of O(n^2), the same integer.
  std::array<int64_t, 64> with{};
  for (uint64_t m : population) {
    for (uint64_t bits = m; bits != 0; bits &= bits - 1)
      ++with[__builtin_ctzll(bits)];
  }
  int64_t sum = 0;
  for (int64_t k : with) sum += k * (static_cast<int64_t>(n) - k);
  d.mean_distance =
      static_cast<double>(sum) / (static_cast<double>(n) * (n - 1) / 2);
  return d;
}

int GeneticOps::clearing_radius() const {
  return std::max(config_.min_distance(), config_.distinct() ? 1 : 0);
}

std::vector<int> GeneticOps::SelectSurvivors(absl::Span<const uint64_t> masks,
                                             absl::Span<const int> fitness,
                                             int mu) const {
  const int radius = clearing_radius();
  if (radius == 0) return SelectBest(fitness, mu);
  const std::vector<int> order =
      SelectBest(fitness, static_cast<int>(fitness.size()));
  std::vector<int> out, cleared;
  // Radius 1 only rejects equal masks: a set answers that in O(1).
  absl::flat_hash_set<uint64_t> seen;
  auto far_enough = [&](uint64_t m) {
    if (radius == 1) return seen.insert(m).second;
    for (int k : out) {
      if (ScenarioDistance(masks[k], m) < radius) return false;
    }
    return true;
  };
  for (int i : order) {
    if (static_cast<int>(out.size()) >= mu) break;
    if (far_enough(masks[i])) {
      out.push_back(i);
    } else {
      cleared.push_back(i);
    }
  }
  for (size_t k = 0; k < cleared.size() && static_cast<int>(out.size()) < mu;
       ++k) {
    out.push_back(cleared[k]);
  }
  return out;
}

}  // namespace scoe
