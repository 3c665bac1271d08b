#include "common/domain/smart_factory.h"

#include <cstring>

#include "absl/base/internal/raw_logging.h"
#include "absl/strings/str_cat.h"

namespace scoe {

Factory::Factory(const FactoryLayout& layout, const Scenario& scenario)
    : Factory(layout, scenario.Mask()) {}

Factory::Factory(const FactoryLayout& layout, uint64_t obstacle_mask)
    : layout_(&layout),
      obstacles_(obstacle_mask),
      blocked_(obstacle_mask | layout.ws_mask) {}

FactoryState Factory::Initial() const {
  FactoryState s;
  s.agent = static_cast<uint8_t>(layout_->start);
  s.carried = -1;
  s.t = 0;
  for (int i = 0; i < layout_->num_items; ++i) {
    s.items[i] = FactoryState::Item(0, layout_->item_start[i]);
  }
  return s;
}

absl::Status CheckState(const FactoryLayout& l, const FactoryState& s) {
  if (s.agent >= l.num_cells) {
    return absl::InvalidArgumentError(
        absl::StrCat("agent: cell ", int{s.agent}, " is off the grid"));
  }
  if (s.carried < -1 || s.carried >= l.num_items) {
    return absl::InvalidArgumentError(absl::StrCat(
        "carried: ", int{s.carried}, " is not an item index or -1"));
  }
  for (int i = 0; i < l.num_items; ++i) {
    const int progress = FactoryState::Progress(s.items[i]);
    if (progress > l.item_length[i] ||
        FactoryState::Location(s.items[i]) >= l.num_workstations ||
        (i == s.carried && progress == l.item_length[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          "items[", i, "]: progress ", progress, " at workstation ",
          FactoryState::Location(s.items[i]), " is not a state of the layout"));
    }
  }
  if (s.t > l.max_steps) {
    return absl::InvalidArgumentError(
        absl::StrCat("t: ", int{s.t}, " is beyond max_steps ", l.max_steps));
  }
  return absl::OkStatus();
}

bool Factory::AllFinished(const FactoryState& s) const {
  const FactoryLayout& l = *layout_;
  for (int i = 0; i < l.num_items; ++i) {
    if (FactoryState::Progress(s.items[i]) < l.item_length[i]) return false;
  }
  return true;
}

bool Factory::TryPickUp(FactoryState& s) const {
  if (s.carried >= 0) return false;
  const FactoryLayout& l = *layout_;
  for (int d = 0; d < 4; ++d) {  // tie rule: north, east, south, west
    const int n = l.neighbour[s.agent][d];
    if (n < 0) continue;
    const int w = l.ws_at[n];
    if (w < 0) continue;
    for (int i = 0; i < l.num_items; ++i) {  // tie rule: lowest item index
      const uint8_t item = s.items[i];
      if (FactoryState::Location(item) == w &&
          FactoryState::Progress(item) < l.item_length[i]) {
        s.carried = static_cast<int8_t>(i);
        return true;
      }
    }
  }
  return false;
}

bool Factory::TryPlace(FactoryState& s) const {
  if (s.carried < 0) return false;
  const FactoryLayout& l = *layout_;
  const int i = s.carried;
  const int progress = FactoryState::Progress(s.items[i]);
  const int type = l.item_sequence[i][progress];
  for (int d = 0; d < 4; ++d) {
    const int n = l.neighbour[s.agent][d];
    if (n < 0) continue;
    const int w = l.ws_at[n];
    if (w < 0 || l.ws_type[w] != type) continue;
    s.items[i] = FactoryState::Item(progress + 1, w);
    s.carried = -1;
    return true;
  }
  return false;
}

StepResult Factory::Step(FactoryState& s, int action) const {
  const FactoryLayout& l = *layout_;
  StepResult r;
  ++s.t;
  if (action < kPickUp) {
    const int n = l.neighbour[s.agent][action];
    if (n < 0 || ((blocked_ >> n) & 1)) {
      r.reward = static_cast<float>(l.reward_collision);
    } else {
      s.agent = static_cast<uint8_t>(n);
      r.reward = static_cast<float>(l.reward_move);
    }
  } else if (action == kPickUp) {
    r.reward =
        static_cast<float>(TryPickUp(s) ? l.reward_valid : l.reward_invalid);
  } else {
    if (TryPlace(s)) {
      r.reward = static_cast<float>(l.reward_valid);
      r.success = AllFinished(s);
    } else {
      r.reward = static_cast<float>(l.reward_invalid);
    }
  }
  r.done = r.success || s.t >= l.max_steps;
  return r;
}

void Factory::WriteObservation(const FactoryState& s, float* out) const {
  const FactoryLayout& l = *layout_;
  const int n = l.num_cells;
  std::memset(out, 0, sizeof(float) * kObservationPlanes * n);
  out[s.agent] = 1.0f;
  float* obstacles = out + n;
  for (uint64_t m = obstacles_; m != 0; m &= m - 1) {
    obstacles[__builtin_ctzll(m)] = 1.0f;
  }
  float* stations = out + 2 * n;
  for (int w = 0; w < l.num_workstations; ++w) stations[l.ws_cell[w]] = 1.0f;
  float* available = out + 3 * n;
  for (int i = 0; i < l.num_items; ++i) {
    const uint8_t item = s.items[i];
    if (i != s.carried && FactoryState::Progress(item) < l.item_length[i]) {
      available[l.ws_cell[FactoryState::Location(item)]] += 1.0f;
    }
  }
  if (s.carried >= 0) {
    float* targets = out + 4 * n;
    const int type =
        l.item_sequence[s.carried][FactoryState::Progress(s.items[s.carried])];
    for (int w = 0; w < l.num_workstations; ++w) {
      if (l.ws_type[w] == type) targets[l.ws_cell[w]] = 1.0f;
    }
  }
}

StepResult SmartFactoryEnv::Step(int action) {
  ABSL_RAW_CHECK(!done_, "Step after the episode ended");
  ABSL_RAW_CHECK(action >= 0 && action < kNumActions, "action out of range");
  const StepResult r = factory_.Step(state_, action);
  done_ = r.done;
  return r;
}

void SmartFactoryEnv::WriteObservation(absl::Span<float> out) const {
  ABSL_RAW_CHECK(static_cast<int>(out.size()) >= factory_.observation_size(),
                 "observation buffer too small");
  factory_.WriteObservation(state_, out.data());
}

void SmartFactoryEnv::set_state(const FactoryState& s) {
  state_ = s;
  done_ = s.t >= factory_.layout().max_steps || factory_.AllFinished(s);
}

}  // namespace scoe
