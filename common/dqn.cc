#include "common/dqn.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "absl/strings/str_cat.h"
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

}  // namespace

DqnLearner::DqnLearner(const DqnConfig& config, const FactoryLayout& layout)
    : config_(config),
      layout_(layout),
      online_(ToNetworkConfig(config.network(), layout)),
      target_(online_),
      adam_(online_.num_params(), AdamFor(config)),
      replay_(config.replay_capacity()) {
  const int in = online_.input_size();
  const int b = config.batch_size();
  obs_.resize(in);
  q1_.resize(kNumActions);
  batch_obs_.resize(static_cast<size_t>(in) * b);
  batch_next_.resize(static_cast<size_t>(in) * b);
  q_.resize(kNumActions * b);
  q_next_.resize(kNumActions * b);
  grad_.resize(kNumActions * b);
  targets_.resize(b);
  batch_actions_.resize(b);
  online_.Reserve(b, /*backward=*/true);
  target_.Reserve(b, /*backward=*/false);
}

absl::StatusOr<std::unique_ptr<DqnLearner>> DqnLearner::Create(
    const DqnConfig& config, const FactoryLayout& layout, uint64_t seed) {
  auto resolved = ResolveDqnConfig(config);
  if (!resolved.ok()) return resolved.status();
  if (auto s = nn::ValidateNetworkConfig(
          ToNetworkConfig(resolved->network(), layout));
      !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("dqn.network: ", s.message()));
  }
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
  const nn::NetworkConfig nc = ToNetworkConfig(resolved->network(), *layout);
  if (auto s = nn::ValidateNetworkConfig(nc); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("dqn.network: ", s.message()));
  }
  // Sizes are checked before anything is allocated (see NetworkFromModel).
  const int64_t params = nn::ParamCount(nc);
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
  ToRepeated(online_.params(), m.mutable_params());
  m.set_episodes(episodes_);
  return m;
}

void DqnLearner::set_parallel(bool on) {
  if (on && !background_) background_ = std::make_unique<BackgroundTask>();
  if (!on) background_.reset();
}

int DqnLearner::Act(const Factory& factory, const FactoryState& s) {
  const double eps = Epsilon(config_, actions_);
  if (rng_.UniformDouble() < eps) {
    return static_cast<int>(rng_.Uniform(kNumActions));
  }
  factory.WriteObservation(s, obs_.data());
  online_.Forward(obs_, 1, absl::MakeSpan(q1_));
  return ArgMax(q1_.data(), kNumActions);
}

float DqnLearner::TrainStep() {
  const int b = config_.batch_size();
  const int in = online_.input_size();
  for (int i = 0; i < b; ++i) {
    const Transition& t =
        replay_.at(static_cast<int>(rng_.Uniform(replay_.size())));
    const Factory f(layout_, t.obstacles());
    f.WriteObservation(t.state,
                       batch_obs_.data() + static_cast<size_t>(i) * in);
    f.WriteObservation(t.next,
                       batch_next_.data() + static_cast<size_t>(i) * in);
    batch_actions_[i] = t.action;
    targets_[i] = t.reward;
    // Reuse grad_ to carry the bootstrap mask until the targets are complete.
    grad_[i] = t.terminal ? 0.0f : 1.0f;
  }
  auto target_forward = [this, b] {
    target_.Forward(batch_next_, b, absl::MakeSpan(q_next_));
  };
  if (background_) {
    background_->Start(target_forward);
  } else {
    target_forward();
  }
  online_.Forward(batch_obs_, b, absl::MakeSpan(q_));
  if (background_) background_->Wait();
  const float gamma = config_.gamma();
  for (int i = 0; i < b; ++i) {
    const float* q = q_next_.data() + i * kNumActions;
    targets_[i] += grad_[i] * gamma * q[ArgMax(q, kNumActions)];
  }
  const float loss = nn::SelectedActionMse(q_, b, kNumActions, batch_actions_,
                                           targets_, absl::MakeSpan(grad_));
  online_.Backward(grad_, b);
  adam_.Step(online_.params(), online_.grads());
  ++gradient_steps_;
  if (gradient_steps_ % config_.target_sync() == 0) {
    target_.CopyParamsFrom(online_);
  }
  return loss;
}

TrainEpisodeResult DqnLearner::TrainEpisode(const Scenario& scenario) {
  const Factory factory(layout_, scenario);
  FactoryState s = factory.Initial();
  TrainEpisodeResult result;
  double loss_sum = 0;
  while (true) {
    const int a = Act(factory, s);
    Transition t;
    t.set_obstacles(factory.obstacles());
    t.state = s;
    const StepResult r = factory.Step(s, a);
    ++actions_;
    t.next = s;
    t.action = static_cast<uint8_t>(a);
    t.terminal = r.success ? 1 : 0;
    t.reward = static_cast<int16_t>(r.reward);
    replay_.Add(t);
    result.score += static_cast<int>(r.reward);
    if (replay_.size() >= std::max(config_.warmup(), 1) &&
        actions_ % config_.train_every() == 0) {
      loss_sum += TrainStep();
      ++result.gradient_steps;
    }
    if (r.done) {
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
