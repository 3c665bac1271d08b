// The DQN's replay buffer: a ring of compact transitions (40 bytes each:
// obstacles, state, next state, action, terminal, steps, reward), never float
// planes. Observations are rebuilt from the states when a minibatch is drawn.
// Optionally prioritized: a sum tree over the slots' priorities for
// proportional sampling (Schaul et al. 2016).
#ifndef SCOE_COMMON_LEARNER_REPLAY_BUFFER_H_
#define SCOE_COMMON_LEARNER_REPLAY_BUFFER_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "common/domain/smart_factory.h"
#include "common/learner/sum_tree.h"
#include "proto/dqn.pb.h"

namespace scoe {

struct Transition {
  // The scenario's obstacle mask, split so the record packs to 40 bytes.
  uint32_t obstacles_lo;
  uint32_t obstacles_hi;
  FactoryState state;
  // The state `steps` actions after `state` (the bootstrap state).
  FactoryState next;
  uint8_t action;
  uint8_t terminal;  // 1: the task was finished within `steps` (no bootstrap)
  uint8_t steps;     // 1 for one-step TD; k for a k-step return
  uint8_t unused;
  // Domain reward; for k steps sum_j gamma^j r_{t+j}, j < k.
  float reward;

  uint64_t obstacles() const {
    return static_cast<uint64_t>(obstacles_hi) << 32 | obstacles_lo;
  }
  void set_obstacles(uint64_t m) {
    obstacles_lo = static_cast<uint32_t>(m);
    obstacles_hi = static_cast<uint32_t>(m >> 32);
  }
};
static_assert(sizeof(Transition) == 40);

class ReplayBuffer {
 public:
  // With `prioritized`, every slot has a priority (new ones: the largest so
  // far, starting at 1) and SampleProportional draws by priority.
  explicit ReplayBuffer(int capacity, bool prioritized = false);

  int capacity() const { return capacity_; }
  int size() const { return static_cast<int>(data_.size()); }
  bool prioritized() const { return tree_ != nullptr; }
  void Add(const Transition& t);
  const Transition& at(int i) const { return data_[i]; }

  // Prioritized only. The slot whose priority interval holds u * total, u in
  // [0, 1).
  int SampleProportional(double u) const;
  double priority(int i) const { return tree_->Get(i); }
  double total_priority() const { return tree_->Total(); }
  // priority >= 0; also raises the priority new transitions get.
  void SetPriority(int i, double priority);
  double max_priority() const { return max_priority_; }

  // Records are stored little-endian as laid out in Transition (every
  // supported target is little-endian).
  void Save(scoe::ReplayData* out) const;
  absl::Status Load(const scoe::ReplayData& in);
  // Whether every record is a transition of `layout` (obstacles on grid
  // cells, both states within bounds, a valid action): loaded records come
  // from files and the network, and the learner indexes tables with them.
  absl::Status CheckRecords(const FactoryLayout& layout) const;

 private:
  int capacity_;
  int next_ = 0;
  std::vector<Transition> data_;
  std::unique_ptr<SumTree> tree_;
  double max_priority_ = 1.0;
};

}  // namespace scoe

#endif  // SCOE_COMMON_LEARNER_REPLAY_BUFFER_H_
