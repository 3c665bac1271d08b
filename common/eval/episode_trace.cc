#include "common/eval/episode_trace.h"

#include <algorithm>
#include <array>

#include "common/domain/smart_factory.h"
#include "common/learner/dqn.h"

namespace scoe {

EpisodeTrace TraceGreedy(nn::Network& net, const FactoryLayout& layout,
                         uint64_t mask) {
  const Factory factory(layout, mask);
  FactoryState s = factory.Initial();
  EpisodeTrace tr;
  tr.cells.push_back(s.agent);
  // The evaluator's loop detector (LockstepEvaluator::Track): the step at
  // which each cell was last entered since the carried item last changed.
  std::array<int, kMaxCells> seen;
  seen.fill(-1);
  seen[s.agent] = 0;
  std::vector<float> obs(factory.observation_size());
  std::array<float, kNumActions> q;
  while (true) {
    factory.WriteObservation(s, obs.data());
    net.Forward(obs, 1, absl::MakeSpan(q));
    const int action = ArgMax(q.data(), kNumActions);
    const FactoryState before = s;
    const StepResult r = factory.Step(s, action);
    tr.actions.push_back(action);
    tr.rewards.push_back(static_cast<int>(r.reward));
    tr.cells.push_back(s.agent);
    tr.score += static_cast<int>(r.reward);
    const int t = s.t;
    if (r.done) {
      tr.success = r.success;
      tr.steps = t;
      return tr;
    }
    if (before.carried != s.carried) {
      seen.fill(-1);
      seen[s.agent] = t;
      continue;
    }
    const int prev = seen[s.agent];
    if (prev < 0) {
      seen[s.agent] = t;
      continue;
    }
    // Steps prev+1..t repeat forever: the evaluator's closed form.
    const int period = t - prev;
    int cycle = 0;
    for (int k = prev + 1; k <= t; ++k) cycle += tr.rewards[k - 1];
    const int remaining = layout.max_steps - t;
    tr.score += (remaining / period) * cycle;
    for (int k = 0; k < remaining % period; ++k) {
      tr.score += tr.rewards[prev + k];
    }
    tr.success = false;
    tr.steps = layout.max_steps;
    tr.looped = true;
    tr.loop_start = prev;
    return tr;
  }
}

EpisodeTrace TracePlan(const FactoryLayout& layout, uint64_t mask,
                       const std::vector<int>& plan) {
  const Factory factory(layout, mask);
  FactoryState s = factory.Initial();
  EpisodeTrace tr;
  tr.cells.push_back(s.agent);
  for (const int action : plan) {
    const StepResult r = factory.Step(s, action);
    tr.actions.push_back(action);
    tr.rewards.push_back(static_cast<int>(r.reward));
    tr.cells.push_back(s.agent);
    tr.score += static_cast<int>(r.reward);
    tr.steps = s.t;
    if (r.done) {
      tr.success = r.success;
      break;
    }
  }
  return tr;
}

std::vector<int> LoopCells(const EpisodeTrace& trace) {
  std::vector<int> out;
  if (!trace.looped) return out;
  for (size_t k = trace.loop_start; k < trace.cells.size(); ++k) {
    if (std::find(out.begin(), out.end(), trace.cells[k]) == out.end()) {
      out.push_back(trace.cells[k]);
    }
  }
  return out;
}

}  // namespace scoe
