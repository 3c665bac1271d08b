// One episode recorded step by step, for people to look at (the Lab's path
// view and failure atlas): where the agent stood after every action, the
// actions and rewards, and, for a greedy episode that revisits a state, where
// the loop it is caught in starts. The greedy trace follows the lockstep
// evaluator's rules (evaluator.h) exactly, loop detection included, so its
// score, success and step count equal EvaluateOne(net, layout, mask, true).
// Stateless functions; not for hot paths (batch-1 forward passes).
#ifndef SCOE_COMMON_EVAL_EPISODE_TRACE_H_
#define SCOE_COMMON_EVAL_EPISODE_TRACE_H_

#include <cstdint>
#include <vector>

#include "common/domain/layout.h"
#include "common/nn/network.h"

namespace scoe {

struct EpisodeTrace {
  // cells[0] is the start; cells[k] the agent's cell after action k-1.
  std::vector<int> cells;
  // The actions taken (see Action) and their rewards, one per step recorded.
  std::vector<int> actions;
  std::vector<int> rewards;
  // The episode's outcome (for a loop: finished in closed form, as the
  // evaluator does; steps is then max_steps although fewer were recorded).
  int score = 0;
  bool success = false;
  int steps = 0;
  // A greedy episode that came back to a state it had been in: from step
  // loop_start (an index into cells) to the last recorded step it repeats
  // forever. loop_start is -1 when it did not loop.
  bool looped = false;
  int loop_start = -1;
};

// The greedy episode of `net` on the scenario `mask` (a valid scenario of
// `layout`).
EpisodeTrace TraceGreedy(nn::Network& net, const FactoryLayout& layout,
                         uint64_t mask);

// The episode of a fixed action sequence (e.g. the solver's plan), stepped by
// the same rules; stops early if the episode ends.
EpisodeTrace TracePlan(const FactoryLayout& layout, uint64_t mask,
                       const std::vector<int>& plan);

// The distinct cells of the loop of `trace` (cells[loop_start..]), in the
// order first visited; empty when it did not loop.
std::vector<int> LoopCells(const EpisodeTrace& trace);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_EPISODE_TRACE_H_
