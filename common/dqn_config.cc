#include "common/dqn_config.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/field_checker.h"

namespace scoe {
std::vector<std::string> DqnPresetNames() { return {"paper", "standard"}; }

absl::StatusOr<DqnConfig> DqnPreset(absl::string_view name) {
  DqnConfig c;
  if (name == "paper") {
    c.set_learning_rate(0.01f);
  } else if (name == "standard") {
    c.set_learning_rate(0.0005f);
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
