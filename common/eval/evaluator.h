// The evaluation engine (what evaluator workers run): greedy episodes of one
// network on many scenarios, stepped in lockstep with one batched forward pass
// per step. A greedy episode in this deterministic domain that revisits a
// state loops forever, so it is finished in closed form instead of being
// stepped to max_steps (exactly the same score). Not thread-safe.
#ifndef SCOE_COMMON_EVAL_EVALUATOR_H_
#define SCOE_COMMON_EVAL_EVALUATOR_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/domain/smart_factory.h"
#include "common/nn/network.h"

namespace scoe {

struct EpisodeOutcome {
  int score = 0;
  bool success = false;
  int steps = 0;          // actions until the end (max_steps when cut short)
  bool loop_cut = false;  // finished in closed form after a revisited state
};

struct EvaluatorStats {
  int64_t episodes = 0;
  int64_t loop_cuts = 0;
  int64_t steps_simulated = 0;  // env steps actually taken
  int64_t forward_passes = 0;
};

class LockstepEvaluator {
 public:
  // `batch` episodes run side by side (e.g. 500).
  LockstepEvaluator(const FactoryLayout& layout, int batch,
                    bool loop_detection = true);

  // One greedy episode per obstacle mask; `out` gets one outcome per mask, in
  // order.
  void Evaluate(nn::Network& net, absl::Span<const uint64_t> obstacle_masks,
                std::vector<EpisodeOutcome>* out);

  const EvaluatorStats& stats() const { return stats_; }
  int batch() const { return batch_; }

 private:
  struct Slot {
    int index;  // into the masks
    uint64_t obstacles;
    FactoryState state;
    int score;
  };
  void Start(Slot& slot, int index, uint64_t mask);
  // Handles the loop detector after a step; true when the episode ended.
  bool Track(int slot_id, const StepResult& r, bool items_changed,
             EpisodeOutcome* outcome);

  const FactoryLayout* layout_;
  int batch_;
  bool loop_detection_;
  EvaluatorStats stats_;
  std::vector<Slot> slots_;
  // Per slot: the time each cell was last visited since the last change of
  // the item state (-1: not yet), and the rewards of the steps since then.
  std::vector<int16_t> seen_;
  std::vector<int16_t> rewards_;
  std::vector<float> obs_;
  std::vector<float> q_;
  std::vector<int> active_;
};

// One greedy episode at a time, forward pass batch 1: the reference that the
// lockstep engine must equal, and the benchmark's baseline.
EpisodeOutcome EvaluateOne(nn::Network& net, const FactoryLayout& layout,
                           uint64_t obstacle_mask, bool loop_detection = false);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_EVALUATOR_H_
