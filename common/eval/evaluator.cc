#include "common/eval/evaluator.h"

#include <algorithm>
#include <cstring>

#include "common/learner/dqn.h"

namespace scoe {

LockstepEvaluator::LockstepEvaluator(const FactoryLayout& layout, int batch,
                                     bool loop_detection)
    : layout_(&layout),
      batch_(std::max(batch, 1)),
      loop_detection_(loop_detection),
      slots_(batch_),
      seen_(static_cast<size_t>(batch_) * kMaxCells, -1),
      rewards_(static_cast<size_t>(batch_) * (layout.max_steps + 1), 0),
      obs_(static_cast<size_t>(batch_) * kObservationPlanes * layout.num_cells),
      q_(static_cast<size_t>(batch_) * kNumActions) {
  active_.reserve(batch_);
}

void LockstepEvaluator::Start(Slot& slot, int index, uint64_t mask) {
  slot.index = index;
  slot.obstacles = mask;
  slot.state = Factory(*layout_, mask).Initial();
  slot.score = 0;
  const int id = static_cast<int>(&slot - slots_.data());
  int16_t* seen = seen_.data() + static_cast<size_t>(id) * kMaxCells;
  std::fill(seen, seen + kMaxCells, -1);
  seen[slot.state.agent] = 0;
}

bool LockstepEvaluator::Track(int id, const StepResult& r, bool items_changed,
                              EpisodeOutcome* outcome) {
  Slot& slot = slots_[id];
  const int t = slot.state.t;
  if (r.done) {
    *outcome = {slot.score, r.success, t, false};
    return true;
  }
  if (!loop_detection_) return false;
  int16_t* seen = seen_.data() + static_cast<size_t>(id) * kMaxCells;
  int16_t* rewards =
      rewards_.data() + static_cast<size_t>(id) * (layout_->max_steps + 1);
  rewards[t] = static_cast<int16_t>(r.reward);
  if (items_changed) {
    std::fill(seen, seen + kMaxCells, -1);
    seen[slot.state.agent] = static_cast<int16_t>(t);
    return false;
  }
  const int prev = seen[slot.state.agent];
  if (prev < 0) {
    seen[slot.state.agent] = static_cast<int16_t>(t);
    return false;
  }
  // The greedy policy sees no clock, so from here it repeats the steps
  // prev+1..t forever (they change no item, so no success can end it).
  const int period = t - prev;
  int cycle = 0;
  for (int k = prev + 1; k <= t; ++k) cycle += rewards[k];
  const int remaining = layout_->max_steps - t;
  int score = slot.score + (remaining / period) * cycle;
  for (int k = 0; k < remaining % period; ++k) score += rewards[prev + 1 + k];
  *outcome = {score, false, layout_->max_steps, true};
  ++stats_.loop_cuts;
  return true;
}

void LockstepEvaluator::Evaluate(nn::Network& net,
                                 absl::Span<const uint64_t> masks,
                                 std::vector<EpisodeOutcome>* out) {
  out->assign(masks.size(), EpisodeOutcome{});
  const int n = static_cast<int>(masks.size());
  const int obs_size = kObservationPlanes * layout_->num_cells;
  int next = 0;
  active_.clear();
  for (int id = 0; id < batch_ && next < n; ++id, ++next) {
    Start(slots_[id], next, masks[next]);
    active_.push_back(id);
  }
  while (!active_.empty()) {
    const int b = static_cast<int>(active_.size());
    for (int i = 0; i < b; ++i) {
      const Slot& slot = slots_[active_[i]];
      Factory(*layout_, slot.obstacles)
          .WriteObservation(slot.state,
                            obs_.data() + static_cast<size_t>(i) * obs_size);
    }
    net.Forward(
        absl::MakeConstSpan(obs_.data(), static_cast<size_t>(b) * obs_size), b,
        absl::MakeSpan(q_.data(), static_cast<size_t>(b) * kNumActions));
    ++stats_.forward_passes;
    int kept = 0;
    for (int i = 0; i < b; ++i) {
      const int id = active_[i];
      Slot& slot = slots_[id];
      const Factory factory(*layout_, slot.obstacles);
      const FactoryState before = slot.state;
      const StepResult r = factory.Step(
          slot.state, ArgMax(q_.data() + i * kNumActions, kNumActions));
      ++stats_.steps_simulated;
      slot.score += static_cast<int>(r.reward);
      const bool items_changed = before.carried != slot.state.carried;
      EpisodeOutcome outcome;
      if (Track(id, r, items_changed, &outcome)) {
        (*out)[slot.index] = outcome;
        ++stats_.episodes;
        if (next < n) {
          Start(slot, next, masks[next]);
          ++next;
          active_[kept++] = id;
        }
      } else {
        active_[kept++] = id;
      }
    }
    active_.resize(kept);
  }
}

EpisodeOutcome EvaluateOne(nn::Network& net, const FactoryLayout& layout,
                           uint64_t mask, bool loop_detection) {
  LockstepEvaluator one(layout, 1, loop_detection);
  std::vector<EpisodeOutcome> out;
  one.Evaluate(net, absl::MakeConstSpan(&mask, 1), &out);
  return out[0];
}

}  // namespace scoe
