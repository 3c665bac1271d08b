// DQN configuration: defaults (SPEC section 3), named presets, validation in
// one place, and the mapping to the network's own config.
#ifndef SCOE_COMMON_LEARNER_DQN_CONFIG_H_
#define SCOE_COMMON_LEARNER_DQN_CONFIG_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "common/nn/network.h"
#include "proto/dqn.pb.h"

namespace scoe {

// Learner presets: "paper" (every paper value, learning rate 0.01, which does
// not learn), "standard" (the same with learning rate 0.0005, which does) and
// "fast" (standard plus the sample-efficiency options chosen by measurement;
// docs/learning.md has the ablation).
std::vector<std::string> DqnPresetNames();
absl::StatusOr<DqnConfig> DqnPreset(absl::string_view name);
// Sets the fields the "fast" preset changes (unresolved: the rest stay unset).
void SetFastOptions(DqnConfig* config);

// Fills every unset field with its default and checks every field; the error
// names the field and its allowed range. The result has every field set.
absl::StatusOr<DqnConfig> ResolveDqnConfig(const DqnConfig& config);

// The network for `config` (resolved) on `layout`'s observation.
nn::NetworkConfig ToNetworkConfig(const NetworkSpec& spec,
                                  const FactoryLayout& layout);

// DqnConfig.loop_rule (proto/dqn.proto): what a training episode does when
// the greedy policy closes a cycle.
enum class LoopRule { kOff, kMark, kCut, kExplore };
std::vector<std::string> LoopRuleNames();
// The rule of a resolved config (unset: off).
LoopRule GetLoopRule(const DqnConfig& config);

// DqnConfig.quantiles (QR-DQN) allows 2 to this many.
inline constexpr int kMaxQuantiles = 200;
// The quantiles per action of a resolved config's network head: 1 (plain
// Q-values) when QR-DQN is off (also for an unresolved 0).
inline int HeadQuantiles(const DqnConfig& config) {
  return config.quantiles() > 1 ? config.quantiles() : 1;
}

// epsilon after `actions` actions (SPEC: 0.1^(t/40000), then 0.1).
double Epsilon(const DqnConfig& config, int64_t actions);

}  // namespace scoe

#endif  // SCOE_COMMON_LEARNER_DQN_CONFIG_H_
