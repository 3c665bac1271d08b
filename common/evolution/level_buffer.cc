#include "common/evolution/level_buffer.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace scoe {

std::vector<double> ReplayDistribution(const CurriculumState& state,
                                       double temperature, double staleness) {
  const int n = state.buffer_size();
  std::vector<double> p(n, 0.0);
  if (n == 0) return p;
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return state.buffer(a).score() > state.buffer(b).score();
  });
  std::vector<double> w(n);
  double w_sum = 0;
  for (int r = 0; r < n; ++r) {
    w[order[r]] = std::pow(1.0 / (r + 1), 1.0 / temperature);
  }
  for (int i = 0; i < n; ++i) w_sum += w[i];
  double age_sum = 0;
  for (int i = 0; i < n; ++i)
    age_sum +=
        static_cast<double>(state.decisions() - state.buffer(i).last_sampled());
  for (int i = 0; i < n; ++i) {
    const double ps = w[i] / w_sum;
    const double pc =
        age_sum > 0 ? static_cast<double>(state.decisions() -
                                          state.buffer(i).last_sampled()) /
                          age_sum
                    : 1.0 / n;
    p[i] = (1 - staleness) * ps + staleness * pc;
  }
  return p;
}

int SampleIndex(absl::Span<const double> p, Rng& rng) {
  double total = 0;
  for (double x : p) total += x;
  const double u = rng.UniformDouble() * total;
  double cum = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    cum += p[i];
    if (u < cum) return static_cast<int>(i);
  }
  return static_cast<int>(p.size()) - 1;
}

int FindLevel(const CurriculumState& state, uint64_t scenario) {
  for (int i = 0; i < state.buffer_size(); ++i) {
    if (state.buffer(i).scenario() == scenario) return i;
  }
  return -1;
}

bool InsertLevel(CurriculumState* state, int capacity, uint64_t scenario,
                 double score, double ret, int64_t stamp) {
  const int at = FindLevel(*state, scenario);
  if (at >= 0) {
    CurriculumLevel* l = state->mutable_buffer(at);
    l->set_score(score);
    l->set_max_return(std::max(l->max_return(), ret));
    return true;
  }
  CurriculumLevel* slot = nullptr;
  if (state->buffer_size() < capacity) {
    slot = state->add_buffer();
  } else {
    int lowest = 0;
    for (int i = 1; i < state->buffer_size(); ++i) {
      if (state->buffer(i).score() < state->buffer(lowest).score()) lowest = i;
    }
    if (!(score > state->buffer(lowest).score())) return false;
    slot = state->mutable_buffer(lowest);
  }
  slot->set_scenario(scenario);
  slot->set_score(score);
  slot->set_last_sampled(stamp);
  slot->set_max_return(ret);
  return true;
}

std::vector<CurriculumLevel> TopLevels(absl::Span<const uint64_t> scenarios,
                                       absl::Span<const double> scores,
                                       int keep) {
  absl::flat_hash_set<uint64_t> seen;
  std::vector<int> order;
  for (size_t i = 0; i < scenarios.size(); ++i) {
    if (seen.insert(scenarios[i]).second) order.push_back(static_cast<int>(i));
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return scores[a] > scores[b]; });
  std::vector<CurriculumLevel> out;
  for (int i : order) {
    if (static_cast<int>(out.size()) >= keep) break;
    CurriculumLevel l;
    l.set_scenario(scenarios[i]);
    l.set_score(scores[i]);
    out.push_back(l);
  }
  return out;
}

}  // namespace scoe
