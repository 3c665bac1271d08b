// The DQN's replay buffer: a ring of compact transitions (36 bytes each:
// obstacles, state, next state, action, reward, terminal), never float
// planes. Observations are rebuilt from the states when a minibatch is drawn.
#ifndef SCOE_COMMON_REPLAY_BUFFER_H_
#define SCOE_COMMON_REPLAY_BUFFER_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "common/smart_factory.h"
#include "proto/dqn.pb.h"

namespace scoe {

struct Transition {
  // The scenario's obstacle mask, split so the record packs to 36 bytes.
  uint32_t obstacles_lo;
  uint32_t obstacles_hi;
  FactoryState state;
  FactoryState next;
  uint8_t action;
  uint8_t terminal;  // 1: the step finished the task (no bootstrap)
  int16_t reward;

  uint64_t obstacles() const {
    return static_cast<uint64_t>(obstacles_hi) << 32 | obstacles_lo;
  }
  void set_obstacles(uint64_t m) {
    obstacles_lo = static_cast<uint32_t>(m);
    obstacles_hi = static_cast<uint32_t>(m >> 32);
  }
};
static_assert(sizeof(Transition) == 36);

class ReplayBuffer {
 public:
  explicit ReplayBuffer(int capacity);

  int capacity() const { return capacity_; }
  int size() const { return static_cast<int>(data_.size()); }
  void Add(const Transition& t);
  const Transition& at(int i) const { return data_[i]; }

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
};

}  // namespace scoe

#endif  // SCOE_COMMON_REPLAY_BUFFER_H_
