#include "common/imitation/imitation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <utility>

#include "absl/base/internal/raw_logging.h"
#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/base/field_checker.h"
#include "common/base/rng.h"
#include "common/domain/scenario.h"
#include "common/imitation/expert.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "common/nn/network.h"

namespace scoe {
namespace {

// Episodes stepped side by side in a DAgger roll-out.
constexpr int kRolloutBatch = 256;
// States the training accuracy is measured on (at most).
constexpr int kAccuracySample = 20000;
// Steps the reported loss is averaged over (the round's last ones).
constexpr int kLossWindow = 1000;

void AppendTrajectory(Expert& expert, uint64_t obstacles,
                      std::vector<LabelledState>* out) {
  const Factory& f = expert.factory();
  FactoryState s = f.Initial();
  while (true) {
    const uint8_t set = expert.OptimalActions(s);
    if (set == 0) return;  // finished (or unfinishable)
    out->push_back({obstacles, s, set});
    const StepResult r = f.Step(s, __builtin_ctz(set));
    if (r.done) return;
  }
}

// One greedy episode of a roll-out: the states it acted in.
struct Rollout {
  uint64_t obstacles = 0;
  std::vector<FactoryState> visited;
  bool success = false;
  int steps = 0;
};

// Greedy episodes of `net` on `masks`, in lockstep; an episode that revisits
// a state (clock aside) is a loop and ends there as a failure.
std::vector<Rollout> RollOut(nn::Network& net, const FactoryLayout& layout,
                             absl::Span<const uint64_t> masks) {
  std::vector<Rollout> out(masks.size());
  const int in = net.input_size();
  std::vector<float> obs, q;
  for (size_t begin = 0; begin < masks.size(); begin += kRolloutBatch) {
    const size_t end = std::min(masks.size(), begin + kRolloutBatch);
    std::vector<Factory> factories;
    std::vector<FactoryState> states;
    std::vector<absl::flat_hash_set<uint64_t>> seen(end - begin);
    std::vector<size_t> active;
    for (size_t i = begin; i < end; ++i) {
      factories.emplace_back(layout, masks[i]);
      states.push_back(factories.back().Initial());
      out[i].obstacles = masks[i];
      active.push_back(i - begin);
    }
    while (!active.empty()) {
      const int n = static_cast<int>(active.size());
      obs.resize(static_cast<size_t>(n) * in);
      q.resize(static_cast<size_t>(n) * kNumActions);
      for (int k = 0; k < n; ++k) {
        const size_t e = active[k];
        factories[e].WriteObservation(states[e],
                                      obs.data() + static_cast<size_t>(k) * in);
      }
      net.Forward(obs, n, absl::MakeSpan(q));
      std::vector<size_t> still;
      for (int k = 0; k < n; ++k) {
        const size_t e = active[k];
        Rollout& r = out[begin + e];
        FactoryState& s = states[e];
        seen[e].insert(StateKey(s));
        r.visited.push_back(s);
        const StepResult step = factories[e].Step(
            s, ArgMax(q.data() + k * kNumActions, kNumActions));
        r.steps = s.t;
        if (step.done) {
          r.success = step.success;
        } else if (!seen[e].contains(StateKey(s))) {
          still.push_back(e);
        }
      }
      active = std::move(still);
    }
  }
  return out;
}

}  // namespace

absl::Status ValidateImitationOptions(const ImitationOptions& o) {
  FieldChecker check("--");
  check.Range("scenarios", o.scenarios, 1, 1e7);
  check.Range("steps", static_cast<double>(o.steps), 0, 1e10);
  check.Range("dagger-rounds", o.dagger_rounds, 0, 1000);
  check.Range("dagger-scenarios", o.dagger_scenarios, 1, 1e7);
  check.Range("dagger-steps", static_cast<double>(o.dagger_steps), 0, 1e10);
  check.Range("batch", o.batch, 1, 4096);
  if (!(o.final_learning_rate == 0 ||
        (o.final_learning_rate > 0 && o.final_learning_rate <= 1))) {
    check.Add(absl::InvalidArgumentError(absl::StrCat(
        "--final-learning-rate: ", o.final_learning_rate,
        " is out of range (allowed 0 for none, or above 0 to 1)")));
  }
  if (!(o.learning_rate > 0 && o.learning_rate <= 1)) {
    check.Add(absl::InvalidArgumentError(
        absl::StrCat("--learning-rate: ", o.learning_rate,
                     " is out of range (allowed above 0 to 1)")));
  }
  return check.status();
}

float OptimalSetCrossEntropy(absl::Span<const float> logits, int batch,
                             int outputs, absl::Span<const uint8_t> sets,
                             absl::Span<float> grad) {
  ABSL_RAW_CHECK(logits.size() >= static_cast<size_t>(batch) * outputs &&
                     grad.size() >= static_cast<size_t>(batch) * outputs &&
                     sets.size() >= static_cast<size_t>(batch) && outputs <= 8,
                 "OptimalSetCrossEntropy: bad sizes");
  double loss = 0;
  double p[8];
  for (int b = 0; b < batch; ++b) {
    const float* z = logits.data() + static_cast<size_t>(b) * outputs;
    ABSL_RAW_CHECK(sets[b] != 0, "OptimalSetCrossEntropy: empty set");
    double m = z[0];
    for (int k = 1; k < outputs; ++k)
      m = std::max(m, static_cast<double>(z[k]));
    double total = 0, in_set = 0;
    for (int k = 0; k < outputs; ++k) {
      p[k] = std::exp(z[k] - m);
      total += p[k];
      if ((sets[b] >> k) & 1) in_set += p[k];
    }
    loss -= std::log(in_set / total);
    for (int k = 0; k < outputs; ++k) {
      const double pk = p[k] / total;
      const double target = ((sets[b] >> k) & 1) ? p[k] / in_set : 0.0;
      grad[static_cast<size_t>(b) * outputs + k] =
          static_cast<float>((pk - target) / batch);
    }
  }
  return static_cast<float>(loss / batch);
}

std::vector<LabelledState> OptimalTrajectory(const FactoryLayout& layout,
                                             uint64_t obstacles) {
  Expert expert(layout, obstacles);
  std::vector<LabelledState> out;
  AppendTrajectory(expert, obstacles, &out);
  return out;
}

absl::StatusOr<ImitationResult> TrainImitation(
    const FactoryLayout& layout, const ImitationOptions& o,
    const ImitationProgress& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (auto s = ValidateImitationOptions(o); !s.ok()) return s;
  DqnConfig config;
  *config.mutable_network() = o.network;
  auto resolved = ResolveDqnConfig(config);
  if (!resolved.ok()) return resolved.status();
  const nn::NetworkConfig nc = ToNetworkConfig(resolved->network(), layout);
  if (auto s = nn::ValidateNetworkConfig(nc); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("dqn.network: ", s.message()));
  }

  std::vector<uint64_t> pool =
      MasksInSelection(o.half, ScenarioSpace(layout).EnumerateMasks());
  if (pool.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the layout has no valid scenario in the ",
                     SelectionName(o.half), " half"));
  }
  Rng order = Rng::Derive(o.seed, "imitate-scenarios");
  for (size_t i = pool.size() - 1; i > 0; --i) {
    std::swap(pool[i], pool[order.Uniform(i + 1)]);
  }
  size_t cursor = 0;
  auto draw = [&](int n) {
    std::vector<uint64_t> out;
    for (int i = 0; i < n; ++i) {
      out.push_back(pool[cursor]);
      cursor = (cursor + 1) % pool.size();
    }
    return out;
  };

  nn::Network net(nc);
  Rng init = Rng::Derive(o.seed, "imitate-init");
  net.InitParams(init);
  nn::AdamConfig ac;
  ac.learning_rate = static_cast<float>(o.learning_rate);
  ac.epsilon = 1e-7f;
  nn::Adam adam(net.num_params(), ac);
  // The round's learning rate: a fresh Adam with the old one's moments.
  auto set_rate = [&](int round) {
    if (o.final_learning_rate <= 0 || o.dagger_rounds == 0) return;
    nn::AdamConfig rc = ac;
    rc.learning_rate = static_cast<float>(
        o.learning_rate *
        std::pow(o.final_learning_rate / o.learning_rate,
                 static_cast<double>(round) / o.dagger_rounds));
    nn::Adam next(net.num_params(), rc);
    std::copy(adam.m().begin(), adam.m().end(), next.m().begin());
    std::copy(adam.v().begin(), adam.v().end(), next.v().begin());
    next.set_step(adam.step());
    adam = std::move(next);
  };
  net.Reserve(o.batch, /*backward=*/true);
  Rng batches = Rng::Derive(o.seed, "imitate-batches");
  Rng sample = Rng::Derive(o.seed, "imitate-accuracy");

  std::vector<LabelledState> data;
  const int in = net.input_size();
  std::vector<float> obs(static_cast<size_t>(o.batch) * in);
  std::vector<float> logits(static_cast<size_t>(o.batch) * kNumActions);
  std::vector<float> grad(logits.size());
  std::vector<uint8_t> sets(o.batch);

  auto train = [&](int64_t steps) {
    std::vector<float> window;
    for (int64_t step = 0; step < steps; ++step) {
      for (int b = 0; b < o.batch; ++b) {
        const LabelledState& x = data[batches.Uniform(data.size())];
        Factory(layout, x.obstacles)
            .WriteObservation(x.state,
                              obs.data() + static_cast<size_t>(b) * in);
        sets[b] = x.optimal;
      }
      net.Forward(obs, o.batch, absl::MakeSpan(logits));
      const float loss = OptimalSetCrossEntropy(logits, o.batch, kNumActions,
                                                sets, absl::MakeSpan(grad));
      net.Backward(grad, o.batch);
      adam.Step(net.params(), net.grads());
      if (steps - step <= kLossWindow) window.push_back(loss);
    }
    double sum = 0;
    for (float l : window) sum += l;
    return window.empty() ? 0.0 : sum / window.size();
  };
  auto accuracy = [&] {
    const int n =
        static_cast<int>(std::min<size_t>(data.size(), kAccuracySample));
    int right = 0;
    std::vector<float> x(in), q(kNumActions);
    for (int i = 0; i < n; ++i) {
      const LabelledState& s = n == static_cast<int>(data.size())
                                   ? data[i]
                                   : data[sample.Uniform(data.size())];
      Factory(layout, s.obstacles).WriteObservation(s.state, x.data());
      net.Forward(x, 1, absl::MakeSpan(q));
      right += (s.optimal >> ArgMax(q.data(), kNumActions)) & 1;
    }
    return n == 0 ? 0.0 : static_cast<double>(right) / n;
  };
  auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                         start)
        .count();
  };

  ImitationResult result;
  {
    ImitationRound r;
    for (uint64_t m : draw(o.scenarios)) {
      Expert expert(layout, m);
      AppendTrajectory(expert, m, &data);
    }
    r.added_states = r.data_size = static_cast<int64_t>(data.size());
    r.mean_loss = train(o.steps);
    r.train_accuracy = accuracy();
    r.seconds = seconds();
    result.rounds.push_back(r);
    if (progress) progress(r);
  }
  for (int round = 1; round <= o.dagger_rounds; ++round) {
    ImitationRound r;
    r.round = round;
    const std::vector<uint64_t> masks = draw(o.dagger_scenarios);
    const std::vector<Rollout> episodes = RollOut(net, layout, masks);
    const size_t before = data.size();
    for (const Rollout& e : episodes) {
      ++r.rolled_out;
      Expert expert(layout, e.obstacles);
      const int optimum = expert.ActionsToGo(expert.factory().Initial());
      r.successes += e.success;
      if (e.success && e.steps == optimum) {
        ++r.optimal;
        continue;
      }
      for (const FactoryState& s : e.visited) {
        const uint8_t set = expert.OptimalActions(s);
        if (set != 0) data.push_back({e.obstacles, s, set});
      }
      AppendTrajectory(expert, e.obstacles, &data);
    }
    r.added_states = static_cast<int64_t>(data.size() - before);
    r.data_size = static_cast<int64_t>(data.size());
    set_rate(round);
    r.mean_loss = train(o.dagger_steps);
    r.train_accuracy = accuracy();
    r.seconds = seconds();
    result.rounds.push_back(r);
    if (progress) progress(r);
  }

  Model& m = result.model;
  m.set_version(1);
  *m.mutable_network() = resolved->network();
  *m.mutable_layout() = layout.source;
  m.mutable_params()->Resize(net.num_params(), 0.0f);
  std::memcpy(m.mutable_params()->mutable_data(), net.params().data(),
              sizeof(float) * net.num_params());
  return result;
}

}  // namespace scoe
