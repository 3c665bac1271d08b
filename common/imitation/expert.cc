#include "common/imitation/expert.h"

#include <algorithm>

namespace scoe {

Expert::Expert(const FactoryLayout& layout, uint64_t obstacles)
    : layout_(&layout), factory_(layout, obstacles), dist_(layout.num_cells) {
  const uint64_t blocked = factory_.blocked();
  std::vector<int> queue;
  queue.reserve(layout.num_cells);
  for (int from = 0; from < layout.num_cells; ++from) {
    std::array<int16_t, kMaxCells>& d = dist_[from];
    d.fill(-1);
    if ((blocked >> from) & 1) continue;
    queue.clear();
    queue.push_back(from);
    d[from] = 0;
    for (size_t head = 0; head < queue.size(); ++head) {
      const int c = queue[head];
      for (int dir = 0; dir < 4; ++dir) {
        const int n = layout.neighbour[c][dir];
        if (n < 0 || ((blocked >> n) & 1) || d[n] >= 0) continue;
        d[n] = static_cast<int16_t>(d[c] + 1);
        queue.push_back(n);
      }
    }
  }
  for (int c = 0; c < layout.num_cells; ++c) {
    if (dist_[layout.start][c] < 0) continue;
    bool next_to_station = false;
    for (int dir = 0; dir < 4; ++dir) {
      const int n = layout.neighbour[c][dir];
      if (n >= 0 && layout.ws_at[n] >= 0) next_to_station = true;
    }
    if (next_to_station) service_.push_back(c);
  }
}

uint64_t StateKey(const FactoryState& s) {
  uint64_t k = 0;
  for (int i = 0; i < kMaxItems; ++i) k = (k << 6) | (s.items[i] & 63);
  k = (k << 4) | static_cast<uint64_t>(s.carried + 1);
  return (k << 6) | s.agent;
}

int Expert::ActionsToGo(const FactoryState& s) {
  if (factory_.AllFinished(s)) return 0;
  const uint64_t key = StateKey(s);
  if (auto it = memo_.find(key); it != memo_.end()) return it->second;
  // The next valid pick-up or place happens at some service cell j after a
  // shortest walk there; what it does depends only on j and the items.
  int best = kUnfinishable;
  const auto& from = dist_[s.agent];
  for (int j : service_) {
    if (from[j] < 0) continue;
    FactoryState next = s;
    next.agent = static_cast<uint8_t>(j);
    const bool valid =
        s.carried < 0 ? factory_.TryPickUp(next) : factory_.TryPlace(next);
    if (!valid) continue;
    const int rest = ActionsToGo(next);
    if (rest == kUnfinishable) continue;
    const int total = from[j] + 1 + rest;
    if (best == kUnfinishable || total < best) best = total;
  }
  memo_[key] = best;
  return best;
}

uint8_t Expert::OptimalActions(const FactoryState& s) {
  const int here = ActionsToGo(s);
  if (here == kUnfinishable || here == 0) return 0;
  uint8_t set = 0;
  for (int a = 0; a < kNumActions; ++a) {
    FactoryState next = s;
    bool progressed;
    if (a < kPickUp) {
      const int n = layout_->neighbour[s.agent][a];
      progressed = n >= 0 && !((factory_.blocked() >> n) & 1);
      if (progressed) next.agent = static_cast<uint8_t>(n);
    } else if (a == kPickUp) {
      progressed = factory_.TryPickUp(next);
    } else {
      progressed = factory_.TryPlace(next);
    }
    // A wasted action leaves the state as it was: one more action to go.
    if (!progressed) continue;
    const int rest = ActionsToGo(next);
    if (rest != kUnfinishable && 1 + rest == here) set |= uint8_t{1} << a;
  }
  return set;
}

int Expert::FirstOptimalAction(const FactoryState& s) {
  const uint8_t set = OptimalActions(s);
  return set == 0 ? -1 : __builtin_ctz(set);
}

}  // namespace scoe
