#include "common/learner/dqn.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "absl/base/internal/raw_logging.h"
#include "absl/strings/str_cat.h"
#include "common/learner/dqn_ops.h"
#include "google/protobuf/util/message_differencer.h"

namespace scoe {
namespace {

nn::AdamConfig AdamFor(const DqnConfig& c) {
  nn::AdamConfig a;
  a.learning_rate = c.learning_rate();
  a.epsilon = c.adam_epsilon();
  return a;
}

void ToRepeated(absl::Span<const float> v,
                google::protobuf::RepeatedField<float>* out) {
  out->Resize(static_cast<int>(v.size()), 0.0f);
  std::memcpy(out->mutable_data(), v.data(), v.size() * sizeof(float));
}

absl::Status FromRepeated(const google::protobuf::RepeatedField<float>& in,
                          absl::string_view field, absl::Span<float> out) {
  if (static_cast<size_t>(in.size()) != out.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, ": ", in.size(), " values, the network has ", out.size()));
  }
  std::memcpy(out.data(), in.data(), out.size() * sizeof(float));
  return absl::OkStatus();
}

absl::Status ValidateNetwork(const DqnConfig& resolved,
                             const FactoryLayout& layout) {
  if (auto s =
          nn::ValidateNetworkConfig(LearnerNetworkConfig(resolved, layout));
      !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("dqn.network: ", s.message()));
  }
  return absl::OkStatus();
}

}  // namespace

nn::NetworkConfig LearnerNetworkConfig(const DqnConfig& config,
                                       const FactoryLayout& layout) {
  nn::NetworkConfig n = ToNetworkConfig(config.network(), layout);
  n.outputs = (config.dueling() ? kNumActions + 1 : kNumActions) *
              HeadQuantiles(config);
  return n;
}

void ExportParams(const DqnConfig& config, absl::Span<const float> online,
                  google::protobuf::RepeatedField<float>* out) {
  const int quantiles = HeadQuantiles(config);
  if (!config.dueling() && quantiles == 1) {
    ToRepeated(online, out);
    return;
  }
  // The output block ends the vector: kernel [units][outputs] then bias
  // [outputs], each row [quantile][A_0 .. A_{n-1}, V] (V with dueling).
  // Rows of the kernel and the bias fold alike: per quantile
  // W'[j][a] = V_j + (A_ja - mean_a A_ja), then the mean over quantiles.
  const int n = kNumActions, per = config.dueling() ? n + 1 : n;
  const int units = config.network().dense_units();
  const int rows = units + 1;
  const size_t head = static_cast<size_t>(rows) * per * quantiles;
  ABSL_RAW_CHECK(online.size() > head, "ExportParams: too few parameters");
  const size_t body = online.size() - head;
  const size_t folded = static_cast<size_t>(rows) * n;
  out->Resize(static_cast<int>(body + folded), 0.0f);
  float* dst = out->mutable_data();
  std::memcpy(dst, online.data(), body * sizeof(float));
  const absl::Span<float> folded_head(dst + body, folded);
  if (quantiles == 1) {
    DuelingQ(online.subspan(body, head), rows, n, folded_head);
    return;
  }
  absl::Span<const float> theta = online.subspan(body, head);
  std::vector<float> aggregated;
  if (config.dueling()) {
    aggregated.resize(static_cast<size_t>(rows) * quantiles * n);
    DuelingQ(theta, rows * quantiles, n, absl::MakeSpan(aggregated));
    theta = aggregated;
  }
  QuantileMeans(theta, rows, quantiles, n, folded_head);
}

DqnLearner::DqnLearner(const DqnConfig& config, const FactoryLayout& layout)
    : config_(config),
      layout_(layout),
      online_(LearnerNetworkConfig(config, layout)),
      target_(online_),
      adam_(online_.num_params(), AdamFor(config)),
      replay_(config.replay_capacity(), config.prioritized_replay()),
      quantiles_(HeadQuantiles(config)),
      head_outputs_((config.dueling() ? kNumActions + 1 : kNumActions) *
                    quantiles_),
      loop_rule_(GetLoopRule(config)) {
  const int in = online_.input_size();
  const int b = config.batch_size();
  obs_.resize(in);
  q1_.resize(head_outputs_);
  batch_obs_.resize(static_cast<size_t>(in) * b);
  batch_next_.resize(static_cast<size_t>(in) * b);
  q_.resize(head_outputs_ * b);
  q_next_.resize(head_outputs_ * b);
  const int q_values = kNumActions * quantiles_;  // per sample, after dueling
  grad_.resize(q_values * b);
  targets_.resize(b);
  batch_actions_.resize(b);
  bootstrap_.resize(b);
  if (config.double_dqn()) q_next_online_.resize(head_outputs_ * b);
  if (config.munchausen()) {
    q_cur_target_.resize(head_outputs_ * b);
    if (config.dueling()) q_cur_target_agg_.resize(kNumActions * b);
  }
  if (config.dueling()) {
    q1_agg_.resize(q_values);
    q_agg_.resize(q_values * b);
    q_next_agg_.resize(q_values * b);
    q_next_online_agg_.resize(q_values * b);
    grad_q_.resize(head_outputs_ * b);
  }
  if (quantiles_ > 1) {
    q1_mean_.resize(kNumActions);
    q_next_mean_.resize(kNumActions * b);
    next_actions_.resize(b);
    quantile_targets_.resize(static_cast<size_t>(quantiles_) * b);
  }
  if (config.prioritized_replay()) {
    batch_slots_.resize(b);
    weights_.resize(b);
    abs_td_.resize(b);
  }
  if (config.grad_clip_norm() > 0) clipped_.resize(online_.num_params());
  if (loop_rule_ != LoopRule::kOff) {
    loop_seen_.resize(kMaxCells);
    loop_rewards_.resize(layout.max_steps + 1);
  }
  pending_.reserve(config.n_step());
  gamma_pow_.resize(config.n_step() + 1);
  for (int k = 0; k <= config.n_step(); ++k) {
    gamma_pow_[k] = static_cast<float>(
        std::pow(static_cast<double>(config.gamma()), static_cast<double>(k)));
  }
  // Exactly gamma, so one-step targets are what they always were.
  gamma_pow_[1] = config.gamma();
  online_.Reserve(b, /*backward=*/true);
  target_.Reserve(b, /*backward=*/false);
}

absl::StatusOr<std::unique_ptr<DqnLearner>> DqnLearner::Create(
    const DqnConfig& config, const FactoryLayout& layout, uint64_t seed) {
  auto resolved = ResolveDqnConfig(config);
  if (!resolved.ok()) return resolved.status();
  if (auto s = ValidateNetwork(*resolved, layout); !s.ok()) return s;
  std::unique_ptr<DqnLearner> l(new DqnLearner(*resolved, layout));
  Rng init = Rng::Derive(seed, "dqn-init");
  l->online_.InitParams(init);
  l->target_.CopyParamsFrom(l->online_);
  l->rng_ = Rng::Derive(seed, "dqn-learner");
  return l;
}

absl::StatusOr<std::unique_ptr<DqnLearner>> DqnLearner::FromState(
    const LearnerState& state) {
  auto layout = LayoutFromProto(state.layout());
  if (!layout.ok()) return layout.status();
  auto resolved = ResolveDqnConfig(state.config());
  if (!resolved.ok()) return resolved.status();
  if (auto s = ValidateNetwork(*resolved, *layout); !s.ok()) return s;
  // Sizes are checked before anything is allocated (see NetworkFromModel).
  const int64_t params =
      nn::ParamCount(LearnerNetworkConfig(*resolved, *layout));
  for (const auto& [field, size] :
       {std::pair<const char*, int>{"learner.online", state.online_size()},
        {"learner.target", state.target_size()},
        {"learner.adam_m", state.adam_m_size()},
        {"learner.adam_v", state.adam_v_size()}}) {
    if (size != params) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, ": ", size, " values, the network has ", params));
    }
  }
  std::unique_ptr<DqnLearner> l(new DqnLearner(*resolved, *layout));
  absl::Status s =
      FromRepeated(state.online(), "learner.online", l->online_.params());
  if (s.ok())
    s = FromRepeated(state.target(), "learner.target", l->target_.params());
  if (s.ok()) s = FromRepeated(state.adam_m(), "learner.adam_m", l->adam_.m());
  if (s.ok()) s = FromRepeated(state.adam_v(), "learner.adam_v", l->adam_.v());
  if (s.ok()) s = l->replay_.Load(state.replay());
  if (s.ok()) s = l->replay_.CheckRecords(l->layout_);
  if (!s.ok()) return s;
  for (int i = 0; i < l->replay_.size(); ++i) {
    const Transition& t = l->replay_.at(i);
    if (t.steps < 1 || t.steps > resolved->n_step() ||
        t.action >= kNumActions) {
      return absl::InvalidArgumentError(absl::StrCat(
          "learner.replay: record ", i, " has steps ",
          static_cast<int>(t.steps), " and action ", static_cast<int>(t.action),
          " (allowed: steps 1 to n_step ", resolved->n_step(),
          ", action below ", kNumActions, ")"));
    }
  }
  if (state.adam_step() < 0 || state.actions() < 0 ||
      state.gradient_steps() < 0 || state.episodes() < 0) {
    return absl::InvalidArgumentError("learner: negative counter");
  }
  l->adam_.set_step(state.adam_step());
  l->actions_ = state.actions();
  l->gradient_steps_ = state.gradient_steps();
  l->episodes_ = state.episodes();
  l->model_version_ = state.model_version();
  const RngState& r = state.rng();
  l->rng_.Restore({r.state_hi(), r.state_lo(), r.inc_hi(), r.inc_lo()});
  return l;
}

void DqnLearner::SaveState(LearnerState* out) const {
  out->Clear();
  *out->mutable_config() = config_;
  *out->mutable_layout() = layout_.source;
  ToRepeated(online_.params(), out->mutable_online());
  ToRepeated(target_.params(), out->mutable_target());
  ToRepeated(adam_.m(), out->mutable_adam_m());
  ToRepeated(adam_.v(), out->mutable_adam_v());
  out->set_adam_step(adam_.step());
  replay_.Save(out->mutable_replay());
  out->set_actions(actions_);
  out->set_gradient_steps(gradient_steps_);
  out->set_episodes(episodes_);
  out->set_model_version(model_version_);
  const Rng::State r = rng_.Save();
  RngState* rs = out->mutable_rng();
  rs->set_state_hi(r.state_hi);
  rs->set_state_lo(r.state_lo);
  rs->set_inc_hi(r.inc_hi);
  rs->set_inc_lo(r.inc_lo);
}

Model DqnLearner::ExportModel() const {
  Model m;
  m.set_version(model_version_);
  *m.mutable_network() = config_.network();
  *m.mutable_layout() = layout_.source;
  ExportParams(config_, online_.params(), m.mutable_params());
  m.set_episodes(episodes_);
  return m;
}

void DqnLearner::set_parallel(bool on) {
  if (on && !background_) background_ = std::make_unique<BackgroundTask>();
  if (!on) background_.reset();
}

int DqnLearner::Act(const Factory& factory, const FactoryState& s,
                    bool* explored) {
  const double eps = Epsilon(config_, actions_);
  *explored = rng_.UniformDouble() < eps;
  if (*explored) return Explore();
  factory.WriteObservation(s, obs_.data());
  online_.Forward(obs_, 1, absl::MakeSpan(q1_));
  const float* q = QFrom(q1_, 1, q1_agg_);
  if (quantiles_ > 1) {
    QuantileMeans(absl::MakeConstSpan(q, kNumActions * quantiles_), 1,
                  quantiles_, kNumActions, absl::MakeSpan(q1_mean_));
    q = q1_mean_.data();
  }
  return ArgMax(q, kNumActions);
}

int DqnLearner::Explore() {
  return static_cast<int>(rng_.Uniform(kNumActions));
}

const float* DqnLearner::QFrom(const std::vector<float>& raw, int batch,
                               std::vector<float>& agg) const {
  if (!config_.dueling()) return raw.data();
  DuelingQ(raw, batch * quantiles_, kNumActions, absl::MakeSpan(agg));
  return agg.data();
}

float DqnLearner::TrainStep() {
  const int b = config_.batch_size();
  const int in = online_.input_size();
  const bool prioritized = config_.prioritized_replay();
  const float scale = config_.reward_scale();
  for (int i = 0; i < b; ++i) {
    const int slot = prioritized
                         ? replay_.SampleProportional(rng_.UniformDouble())
                         : static_cast<int>(rng_.Uniform(replay_.size()));
    if (prioritized) batch_slots_[i] = slot;
    const Transition& t = replay_.at(slot);
    const Factory f(layout_, t.obstacles());
    f.WriteObservation(t.state,
                       batch_obs_.data() + static_cast<size_t>(i) * in);
    f.WriteObservation(t.next,
                       batch_next_.data() + static_cast<size_t>(i) * in);
    batch_actions_[i] = t.action;
    targets_[i] = t.reward * scale;
    bootstrap_[i] = t.terminal ? 0.0f : gamma_pow_[t.steps];
  }
  if (prioritized) {
    // w_i = (N P(i))^-beta, normalised by the minibatch's largest.
    const double frac = std::min(
        1.0, static_cast<double>(actions_) / config_.priority_beta_actions());
    const double beta = config_.priority_beta_start() +
                        (1.0 - config_.priority_beta_start()) * frac;
    const double total = replay_.total_priority();
    const double n = replay_.size();
    double max_w = 0;
    for (int i = 0; i < b; ++i) {
      const double p = replay_.priority(batch_slots_[i]) / total;
      const double w = std::pow(n * p, -beta);
      weights_[i] = static_cast<float>(w);
      max_w = std::max(max_w, w);
    }
    for (int i = 0; i < b; ++i) {
      weights_[i] = static_cast<float>(weights_[i] / max_w);
    }
  }
  const bool munchausen = config_.munchausen();
  auto target_forward = [this, b, munchausen] {
    target_.Forward(batch_next_, b, absl::MakeSpan(q_next_));
    // Munchausen's log-policy bonus is the target network's on s.
    if (munchausen) {
      target_.Forward(batch_obs_, b, absl::MakeSpan(q_cur_target_));
    }
  };
  if (background_) {
    background_->Start(target_forward);
  } else {
    target_forward();
  }
  // The online pass on the next states goes first: Backward needs the
  // activations of the pass on the current states.
  if (config_.double_dqn()) {
    online_.Forward(batch_next_, b, absl::MakeSpan(q_next_online_));
  }
  online_.Forward(batch_obs_, b, absl::MakeSpan(q_));
  if (background_) background_->Wait();
  const float* qn = QFrom(q_next_, b, q_next_agg_);
  if (munchausen) {
    const float* qc = QFrom(q_cur_target_, b, q_cur_target_agg_);
    const size_t n = static_cast<size_t>(b) * kNumActions;
    MunchausenTargets(absl::MakeConstSpan(qc, n), absl::MakeConstSpan(qn, n), b,
                      kNumActions, batch_actions_, targets_, bootstrap_,
                      config_.munchausen_alpha(), config_.munchausen_tau(),
                      config_.munchausen_clip(), absl::MakeSpan(targets_));
  } else if (quantiles_ > 1) {
    // a* = argmax of the quantile means: the target network's, or the
    // online network's with double DQN.
    const float* qo = config_.double_dqn()
                          ? QFrom(q_next_online_, b, q_next_online_agg_)
                          : qn;
    const size_t n = static_cast<size_t>(b) * quantiles_ * kNumActions;
    QuantileMeans(absl::MakeConstSpan(qo, n), b, quantiles_, kNumActions,
                  absl::MakeSpan(q_next_mean_));
    for (int i = 0; i < b; ++i) {
      next_actions_[i] =
          ArgMax(q_next_mean_.data() + i * kNumActions, kNumActions);
    }
    QuantileTargets(absl::MakeConstSpan(qn, n), b, quantiles_, kNumActions,
                    next_actions_, targets_, bootstrap_,
                    absl::MakeSpan(quantile_targets_));
  } else {
    const float* qo = config_.double_dqn()
                          ? QFrom(q_next_online_, b, q_next_online_agg_)
                          : qn;
    for (int i = 0; i < b; ++i) {
      const float* q = qn + i * kNumActions;
      const int a = ArgMax(qo + i * kNumActions, kNumActions);
      targets_[i] += bootstrap_[i] * q[a];
    }
  }
  const bool plain_mse =
      config_.huber_delta() == 0 && !prioritized && quantiles_ == 1;
  const float* qcur = QFrom(q_, b, q_agg_);
  const absl::Span<const float> qspan(
      qcur, static_cast<size_t>(b) * quantiles_ * kNumActions);
  const absl::Span<const float> weights =
      prioritized ? absl::Span<const float>(weights_)
                  : absl::Span<const float>();
  // Prioritized replay's |TD error|; with QR-DQN each sample's loss.
  const absl::Span<float> abs_td =
      prioritized ? absl::MakeSpan(abs_td_) : absl::Span<float>();
  float loss;
  if (quantiles_ > 1) {
    loss = QuantileHuberLoss(
        qspan, b, quantiles_, kNumActions, batch_actions_, quantile_targets_,
        weights, config_.quantile_huber_kappa(), absl::MakeSpan(grad_), abs_td);
  } else if (plain_mse) {
    loss = nn::SelectedActionMse(qspan, b, kNumActions, batch_actions_,
                                 targets_, absl::MakeSpan(grad_));
  } else {
    loss = TdLoss(qspan, b, kNumActions, batch_actions_, targets_, weights,
                  config_.huber_delta(), absl::MakeSpan(grad_), abs_td);
  }
  if (config_.dueling()) {
    DuelingBackward(grad_, b * quantiles_, kNumActions,
                    absl::MakeSpan(grad_q_));
    online_.Backward(grad_q_, b);
  } else {
    online_.Backward(grad_, b);
  }
  if (config_.grad_clip_norm() > 0) {
    ClipByNorm(online_.grads(), config_.grad_clip_norm(),
               absl::MakeSpan(clipped_));
    adam_.Step(online_.params(), clipped_);
  } else {
    adam_.Step(online_.params(), online_.grads());
  }
  if (prioritized) {
    for (int i = 0; i < b; ++i) {
      replay_.SetPriority(
          batch_slots_[i],
          std::pow(static_cast<double>(abs_td_[i]) + config_.priority_epsilon(),
                   static_cast<double>(config_.priority_alpha())));
    }
  }
  ++gradient_steps_;
  if (config_.target_tau() > 0) {
    PolyakUpdate(online_.params(), config_.target_tau(), target_.params());
  } else if (gradient_steps_ % config_.target_sync() == 0) {
    target_.CopyParamsFrom(online_);
  }
  return loss;
}

void DqnLearner::Emit(size_t from, bool terminal) {
  // pending_[from..] as one transition: its rewards discounted, the last
  // next state as the bootstrap state.
  float rewards[128];
  const size_t k = pending_.size() - from;
  for (size_t i = 0; i < k; ++i) rewards[i] = pending_[from + i].reward;
  Transition t = pending_[from];
  t.next = pending_.back().next;
  t.steps = static_cast<uint8_t>(k);
  t.terminal = terminal ? 1 : 0;
  t.reward = static_cast<float>(
      DiscountedSum(absl::MakeConstSpan(rewards, k), config_.gamma()));
  replay_.Add(t);
}

LoopContinuation ContinueLoop(absl::Span<const float> rewards, int prev,
                              int now, int max_steps, double gamma) {
  // From `now` the greedy policy repeats the steps prev+1..now until
  // max_steps (the state is the same and it sees no clock).
  LoopContinuation c;
  const int period = now - prev;
  double discount = 1;
  for (int k = 0; k < max_steps - now; ++k) {
    const float r = rewards[prev + 1 + k % period];
    c.score += static_cast<int>(r);
    c.value += discount * r;
    discount *= gamma;
  }
  return c;
}

TrainEpisodeResult DqnLearner::TrainEpisode(const Scenario& scenario) {
  const Factory factory(layout_, scenario);
  FactoryState s = factory.Initial();
  TrainEpisodeResult result;
  double loss_sum = 0;
  const size_t n = config_.n_step();
  pending_.clear();
  const bool track_loops = loop_rule_ != LoopRule::kOff;
  int last_explored = -1;   // time of the last action epsilon drew
  bool break_loop = false;  // "explore": the next action is drawn at random
  if (track_loops) {
    std::fill(loop_seen_.begin(), loop_seen_.end(), int16_t{-1});
    loop_seen_[s.agent] = 0;
  }
  while (true) {
    bool explored = break_loop;
    const int a = break_loop ? Explore() : Act(factory, s, &explored);
    break_loop = false;
    Transition t{};
    t.set_obstacles(factory.obstacles());
    t.state = s;
    const int8_t carried_before = s.carried;
    const StepResult r = factory.Step(s, a);
    ++actions_;
    t.next = s;
    t.action = static_cast<uint8_t>(a);
    t.terminal = r.success ? 1 : 0;
    t.steps = 1;
    t.reward = static_cast<float>(r.reward);
    bool loop_cut = false;
    if (track_loops && !r.done) {
      const int now = s.t;
      if (explored) last_explored = now;
      loop_rewards_[now] = r.reward;
      if (s.carried != carried_before) {
        std::fill(loop_seen_.begin(), loop_seen_.end(), int16_t{-1});
      } else if (const int prev = loop_seen_[s.agent];
                 prev >= 0 && last_explored <= prev) {
        // A greedy cycle: what the evaluator would cut as a failure.
        ++result.loop_closures;
        if (loop_rule_ == LoopRule::kExplore) {
          break_loop = true;  // the transition stays as it is
        } else {
          const LoopContinuation c = ContinueLoop(
              loop_rewards_, prev, now, layout_.max_steps, config_.gamma());
          t.terminal = 1;
          t.reward = static_cast<float>(r.reward + config_.gamma() * c.value);
          if (loop_rule_ == LoopRule::kCut) {
            loop_cut = true;
            result.score += c.score;
          }
        }
      }
      loop_seen_[s.agent] = static_cast<int16_t>(now);
    }
    if (n == 1) {
      replay_.Add(t);
    } else {
      pending_.push_back(t);
      if (r.done) {
        // Success: no bootstrap; truncation: bootstrap from the last state.
        for (size_t j = 0; j < pending_.size(); ++j) Emit(j, r.success);
        pending_.clear();
      } else if (pending_.size() == n) {
        Emit(0, false);
        pending_.erase(pending_.begin());
      }
    }
    result.score += static_cast<int>(r.reward);
    if (replay_.size() >= std::max(config_.warmup(), 1) &&
        actions_ % config_.train_every() == 0) {
      loss_sum += TrainStep();
      ++result.gradient_steps;
    }
    if (r.done || loop_cut) {
      result.success = r.success;
      result.steps = s.t;
      break;
    }
  }
  ++episodes_;
  if (result.gradient_steps > 0)
    result.td_loss = loss_sum / result.gradient_steps;
  return result;
}

absl::StatusOr<nn::Network> NetworkFromModel(const Model& model,
                                             const FactoryLayout& layout) {
  DqnConfig c;
  *c.mutable_network() = model.network();
  auto resolved = ResolveDqnConfig(c);
  if (!resolved.ok()) return resolved.status();
  const nn::NetworkConfig nc = ToNetworkConfig(resolved->network(), layout);
  if (auto s = nn::ValidateNetworkConfig(nc); !s.ok()) return s;
  // Checked before the network is allocated: a small corrupt file must not
  // make the reader allocate a large network.
  if (model.params_size() != nn::ParamCount(nc)) {
    return absl::InvalidArgumentError(
        absl::StrCat("model.params: ", model.params_size(),
                     " values, the network has ", nn::ParamCount(nc)));
  }
  nn::Network net(nc);
  if (auto s = FromRepeated(model.params(), "model.params", net.params());
      !s.ok()) {
    return s;
  }
  return net;
}

}  // namespace scoe
