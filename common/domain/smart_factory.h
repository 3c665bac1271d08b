// The grid-world smart factory of SPEC section 2: the compact episode state,
// the rules (`Factory`, one layout plus one scenario's obstacles), and
// `SmartFactoryEnv`, the Environment implementation. The rules are plain
// functions of a copyable 12-byte state so that replay buffers, the planner and
// lockstep evaluators can hold millions of states and step them without
// virtual calls.
#ifndef SCOE_COMMON_DOMAIN_SMART_FACTORY_H_
#define SCOE_COMMON_DOMAIN_SMART_FACTORY_H_

#include <array>
#include <cstdint>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "common/domain/environment.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"

namespace scoe {

// Everything that changes during an episode. Item byte: progress (number of
// processing steps done, bits 0-2) and the workstation it sits at (bits 3-5);
// an item being carried keeps its byte and is named by `carried`.
struct FactoryState {
  uint8_t agent = 0;    // cell index
  int8_t carried = -1;  // item index or -1
  uint16_t t = 0;       // actions taken so far
  std::array<uint8_t, kMaxItems> items{};

  static int Progress(uint8_t item) { return item & 7; }
  static int Location(uint8_t item) { return item >> 3; }
  static uint8_t Item(int progress, int location) {
    return static_cast<uint8_t>(progress | (location << 3));
  }
  bool operator==(const FactoryState& o) const {
    return agent == o.agent && carried == o.carried && t == o.t &&
           items == o.items;
  }
};
static_assert(sizeof(FactoryState) == 12);

// Whether `s` lies within `layout`'s bounds (what persisted states must be
// checked for before the rules or the observation index tables with them):
// the agent on a grid cell; `carried` -1 or an
// unfinished item; every item's progress at most its sequence length and its
// location a workstation; t at most max_steps. The message names the field.
absl::Status CheckState(const FactoryLayout& layout, const FactoryState& s);

inline constexpr int kObservationPlanes = 5;

// The rules for one layout and one set of obstacles. Cheap to construct;
// holds a reference to the layout, which must outlive it.
class Factory {
 public:
  Factory(const FactoryLayout& layout, const Scenario& scenario);
  Factory(const FactoryLayout& layout, uint64_t obstacle_mask);

  const FactoryLayout& layout() const { return *layout_; }
  uint64_t obstacles() const { return obstacles_; }
  // Obstacles and workstations: the cells the agent cannot enter.
  uint64_t blocked() const { return blocked_; }

  FactoryState Initial() const;
  // Applies one action (0..5, see Action), counting it against max_steps.
  StepResult Step(FactoryState& s, int action) const;
  // Pick-up / place at the agent's cell without counting a step: true when
  // valid (and applied). The planner uses these, so plans follow the same
  // rules.
  bool TryPickUp(FactoryState& s) const;
  bool TryPlace(FactoryState& s) const;
  bool AllFinished(const FactoryState& s) const;

  int observation_size() const {
    return kObservationPlanes * layout_->num_cells;
  }
  // 5 planes of rows x cols (SPEC): agent, obstacles, workstations, items
  // available for pick-up per workstation, where the carried item can go.
  void WriteObservation(const FactoryState& s, float* out) const;

 private:
  const FactoryLayout* layout_;
  uint64_t obstacles_;
  uint64_t blocked_;
};

class SmartFactoryEnv final : public Environment {
 public:
  SmartFactoryEnv(const FactoryLayout& layout, const Scenario& scenario)
      : factory_(layout, scenario), state_(factory_.Initial()) {}

  int num_actions() const override { return kNumActions; }
  std::array<int, 3> observation_shape() const override {
    return {kObservationPlanes, factory_.layout().rows, factory_.layout().cols};
  }
  void Reset() override {
    state_ = factory_.Initial();
    done_ = false;
  }
  StepResult Step(int action) override;
  bool done() const override { return done_; }
  void WriteObservation(absl::Span<float> out) const override;

  const FactoryState& state() const { return state_; }
  void set_state(const FactoryState& s);
  const Factory& factory() const { return factory_; }

 private:
  Factory factory_;
  FactoryState state_;
  bool done_ = false;
};

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_SMART_FACTORY_H_
