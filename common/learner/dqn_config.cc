#include "common/learner/dqn_config.h"

#include <cmath>
#include <utility>

#include "absl/algorithm/container.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/base/field_checker.h"

namespace scoe {

void SetFastOptions(DqnConfig* c) {
  c->set_learning_rate(0.0005f);
  // A shorter horizon than the paper's 0.95 and milder prioritization than
  // Schaul et al.'s 0.6: chosen on a validation set (docs/learning.md,
  // "Second tuning round").
  c->set_gamma(0.85f);
  c->set_double_dqn(true);
  c->set_huber_delta(1.0f);
  c->set_reward_scale(0.01f);
  // n-step returns (n_step 3) made it slower: docs/learning.md, ablation.
  c->set_dueling(true);
  c->set_prioritized_replay(true);
  c->set_priority_alpha(0.2f);
  c->set_grad_clip_norm(10.0f);
  c->set_target_tau(0.005f);
}

std::vector<std::string> LoopRuleNames() {
  return {"off", "mark", "cut", "explore"};
}

LoopRule GetLoopRule(const DqnConfig& c) {
  if (c.loop_rule() == "mark") return LoopRule::kMark;
  if (c.loop_rule() == "cut") return LoopRule::kCut;
  if (c.loop_rule() == "explore") return LoopRule::kExplore;
  return LoopRule::kOff;
}

std::vector<std::string> DqnPresetNames() {
  return {"paper", "standard", "fast"};
}

absl::StatusOr<DqnConfig> DqnPreset(absl::string_view name) {
  DqnConfig c;
  if (name == "paper") {
    c.set_learning_rate(0.01f);
  } else if (name == "standard") {
    c.set_learning_rate(0.0005f);
  } else if (name == "fast") {
    SetFastOptions(&c);
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown learner preset '", name,
        "' (allowed: ", absl::StrJoin(DqnPresetNames(), ", "), ")"));
  }
  return ResolveDqnConfig(c);
}

absl::StatusOr<DqnConfig> ResolveDqnConfig(const DqnConfig& in) {
  DqnConfig c = in;
  NetworkSpec* n = c.mutable_network();
  if (!n->has_conv_layers()) n->set_conv_layers(3);
  if (!n->has_filters()) n->set_filters(64);
  if (!n->has_kernel()) n->set_kernel(3);
  if (!n->has_padding()) n->set_padding("valid");
  if (!n->has_dense_units()) n->set_dense_units(128);
  if (!c.has_learning_rate()) c.set_learning_rate(0.0005f);
  if (!c.has_adam_epsilon()) c.set_adam_epsilon(1e-7f);
  if (!c.has_gamma()) c.set_gamma(0.95f);
  if (!c.has_epsilon_start()) c.set_epsilon_start(1.0f);
  if (!c.has_epsilon_end()) c.set_epsilon_end(0.1f);
  if (!c.has_epsilon_decay_actions()) c.set_epsilon_decay_actions(40000);
  if (!c.has_replay_capacity()) c.set_replay_capacity(50000);
  if (!c.has_batch_size()) c.set_batch_size(32);
  if (!c.has_train_every()) c.set_train_every(4);
  if (!c.has_warmup()) c.set_warmup(1000);
  if (!c.has_target_sync()) c.set_target_sync(1000);
  if (!c.has_double_dqn()) c.set_double_dqn(false);
  if (!c.has_huber_delta()) c.set_huber_delta(0.0f);
  if (!c.has_reward_scale()) c.set_reward_scale(1.0f);
  if (!c.has_n_step()) c.set_n_step(1);
  if (!c.has_dueling()) c.set_dueling(false);
  if (!c.has_prioritized_replay()) c.set_prioritized_replay(false);
  if (!c.has_priority_alpha()) c.set_priority_alpha(0.6f);
  if (!c.has_priority_beta_start()) c.set_priority_beta_start(0.4f);
  if (!c.has_priority_beta_actions()) c.set_priority_beta_actions(300000);
  if (!c.has_priority_epsilon()) c.set_priority_epsilon(1e-3f);
  if (!c.has_grad_clip_norm()) c.set_grad_clip_norm(0.0f);
  if (!c.has_target_tau()) c.set_target_tau(0.0f);

  FieldChecker check("dqn.");
  check.Range("network.conv_layers", n->conv_layers(), 1, 6);
  check.Range("network.filters", n->filters(), 1, 512);
  check.Range("network.kernel", n->kernel(), 1, 7);
  if (n->kernel() % 2 == 0) {
    check.Add(absl::InvalidArgumentError(
        absl::StrCat("dqn.network.kernel: ", n->kernel(),
                     " is even (allowed: odd, 1 to 7)")));
  }
  if (n->padding() != "valid" && n->padding() != "same") {
    check.Add(absl::InvalidArgumentError(absl::StrCat(
        "dqn.network.padding: '", n->padding(), "' (allowed: valid, same)")));
  }
  check.Range("network.dense_units", n->dense_units(), 1, 4096);
  check.Range("learning_rate", c.learning_rate(), 1e-8, 1.0);
  check.Range("adam_epsilon", c.adam_epsilon(), 1e-12, 1.0);
  check.Range("gamma", c.gamma(), 0.0, 1.0);
  check.Range("epsilon_start", c.epsilon_start(), 0.0, 1.0);
  check.Range("epsilon_end", c.epsilon_end(), 0.0, 1.0);
  check.Range("epsilon_decay_actions", c.epsilon_decay_actions(), 1, 1e12);
  check.Range("replay_capacity", c.replay_capacity(), 1, 1e7);
  check.Range("batch_size", c.batch_size(), 1, 4096);
  check.Range("train_every", c.train_every(), 1, 1e6);
  check.Range("warmup", c.warmup(), 0, 1e7);
  check.Range("target_sync", c.target_sync(), 1, 1e9);
  check.Range("huber_delta", c.huber_delta(), 0, 1e6);
  check.Range("reward_scale", c.reward_scale(), 1e-6, 1000);
  check.Range("n_step", c.n_step(), 1, 100);
  check.Range("priority_alpha", c.priority_alpha(), 0, 1);
  check.Range("priority_beta_start", c.priority_beta_start(), 0, 1);
  check.Range("priority_beta_actions", c.priority_beta_actions(), 1, 1e12);
  check.Range("priority_epsilon", c.priority_epsilon(), 1e-12, 1e6);
  check.Range("grad_clip_norm", c.grad_clip_norm(), 0, 1e9);
  check.Range("target_tau", c.target_tau(), 0, 1);
  // Unset stays unset and an explicit "off" is cleared: the default adds no
  // byte to a resolved config (job ids, learner states, golden hashes).
  if (c.has_loop_rule() && c.loop_rule() == "off") c.clear_loop_rule();
  if (c.has_loop_rule()) {
    if (!absl::c_linear_search(LoopRuleNames(), c.loop_rule())) {
      check.Add(absl::InvalidArgumentError(absl::StrCat(
          "dqn.loop_rule: '", c.loop_rule(),
          "' (allowed: ", absl::StrJoin(LoopRuleNames(), ", "), ")")));
    } else if (GetLoopRule(c) != LoopRule::kExplore && c.n_step() != 1) {
      check.Add(absl::InvalidArgumentError(
          absl::StrCat("dqn.loop_rule: '", c.loop_rule(),
                       "' needs n_step 1 (n_step is ", c.n_step(), ")")));
    }
  }
  // Munchausen: as loop_rule, the default (off) adds no byte; its three
  // parameters are resolved only when it is on.
  if (c.has_munchausen() && !c.munchausen()) c.clear_munchausen();
  if (c.munchausen()) {
    if (!c.has_munchausen_alpha()) c.set_munchausen_alpha(0.9f);
    if (!c.has_munchausen_tau()) c.set_munchausen_tau(0.03f);
    if (!c.has_munchausen_clip()) c.set_munchausen_clip(-1.0f);
    check.Range("munchausen_alpha", c.munchausen_alpha(), 0, 1);
    check.Range("munchausen_tau", c.munchausen_tau(), 1e-6, 100);
    if (!(c.munchausen_clip() >= -1e6 && c.munchausen_clip() < 0)) {
      check.Add(absl::InvalidArgumentError(absl::StrFormat(
          "dqn.munchausen_clip: %g is out of range (allowed -1e6 to below 0)",
          c.munchausen_clip())));
    }
    if (c.double_dqn()) {
      check.Add(absl::InvalidArgumentError(
          "dqn.munchausen: does not combine with double_dqn (allowed: "
          "double_dqn false; the soft bootstrap over the target network's "
          "policy replaces double DQN's argmax)"));
    }
    if (c.n_step() != 1) {
      check.Add(absl::InvalidArgumentError(absl::StrCat(
          "dqn.munchausen: needs n_step 1 (n_step is ", c.n_step(),
          "; allowed: 1, since the log-policy bonuses of the steps inside an "
          "n-step return are not stored)")));
    }
  } else {
    for (const auto& [field, set] :
         {std::pair<const char*, bool>{"munchausen_alpha",
                                       c.has_munchausen_alpha()},
          {"munchausen_tau", c.has_munchausen_tau()},
          {"munchausen_clip", c.has_munchausen_clip()}}) {
      if (set) {
        check.Add(absl::InvalidArgumentError(
            absl::StrCat("dqn.", field,
                         ": set while munchausen is off (allowed: only "
                         "with munchausen: true)")));
      }
    }
  }
  // QR-DQN: as munchausen, off (unset or 0) adds no byte.
  if (c.has_quantiles() && c.quantiles() == 0) c.clear_quantiles();
  if (c.has_quantiles()) {
    if (!c.has_quantile_huber_kappa()) c.set_quantile_huber_kappa(1.0f);
    if (c.quantiles() < 2 || c.quantiles() > kMaxQuantiles) {
      check.Add(absl::InvalidArgumentError(absl::StrCat(
          "dqn.quantiles: ", c.quantiles(), " is out of range (allowed 2 to ",
          kMaxQuantiles, ", or 0 for off)")));
    }
    check.Range("quantile_huber_kappa", c.quantile_huber_kappa(), 0, 1e6);
    if (c.munchausen()) {
      check.Add(absl::InvalidArgumentError(
          "dqn.quantiles: does not combine with munchausen (allowed: "
          "munchausen false; its soft bootstrap is defined on Q-values, not "
          "on quantiles)"));
    }
    if (c.huber_delta() != 0) {
      check.Add(absl::InvalidArgumentError(absl::StrFormat(
          "dqn.quantiles: needs huber_delta 0 (huber_delta is %g; allowed: "
          "0, since quantile_huber_kappa is the quantile loss's threshold)",
          c.huber_delta())));
    }
  } else if (c.has_quantile_huber_kappa()) {
    check.Add(absl::InvalidArgumentError(absl::StrCat(
        "dqn.quantile_huber_kappa: set while quantiles is off (allowed: only "
        "with quantiles 2 to ",
        kMaxQuantiles, ")")));
  }
  if (!check.status().ok()) return check.status();
  return c;
}

nn::NetworkConfig ToNetworkConfig(const NetworkSpec& spec,
                                  const FactoryLayout& layout) {
  nn::NetworkConfig n;
  n.in_channels = 5;
  n.height = layout.rows;
  n.width = layout.cols;
  n.conv_layers = spec.conv_layers();
  n.filters = spec.filters();
  n.kernel = spec.kernel();
  n.padding =
      spec.padding() == "same" ? nn::Padding::kSame : nn::Padding::kValid;
  n.dense_units = spec.dense_units();
  n.outputs = kNumActions;
  return n;
}

double Epsilon(const DqnConfig& c, int64_t actions) {
  if (actions >= c.epsilon_decay_actions()) return c.epsilon_end();
  if (c.epsilon_start() <= 0) return c.epsilon_end();
  const double frac = static_cast<double>(actions) / c.epsilon_decay_actions();
  return c.epsilon_start() *
         std::pow(static_cast<double>(c.epsilon_end()) / c.epsilon_start(),
                  frac);
}

}  // namespace scoe
