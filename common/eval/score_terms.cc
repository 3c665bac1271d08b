#include "common/eval/score_terms.h"

#include <algorithm>
#include <cmath>

#include "common/base/rng.h"
#include "common/domain/smart_factory.h"
#include "common/learner/dqn.h"

namespace scoe {
namespace {

// One episode to run: a rollout (its own stream) or the greedy episode
// whose value terms are recorded.
struct Episode {
  int index = 0;  // into the masks
  uint64_t mask = 0;
  bool record = false;
  Rng rng;
  FactoryState state;
  // Recorded episodes: the last step's Q(s, a) and scaled reward, waiting
  // for V(s') (pending), and the sums.
  bool pending = false;
  bool truncated = false;  // only the bootstrap of the last step is left
  double last_q = 0, last_r = 0;
  double discount = 1;
  double pvl_sum = 0, value_sum = 0, ret = 0;
  int steps = 0;
};

float MaxOf(const float* q) { return q[ArgMax(q, kNumActions)]; }

}  // namespace

void ComputeScoreTerms(nn::Network& net, const FactoryLayout& layout,
                       absl::Span<const uint64_t> masks,
                       const ScoreTermsRequest& req, int batch,
                       std::vector<ScoreTerms>* out) {
  out->assign(masks.size(), ScoreTerms{});
  std::vector<Episode> todo;
  for (size_t i = 0; i < masks.size(); ++i) {
    if (req.value_terms) {
      Episode e;
      e.index = static_cast<int>(i);
      e.mask = masks[i];
      e.record = true;
      todo.push_back(e);
    }
    for (int k = 0; k < req.rollouts; ++k) {
      Episode e;
      e.index = static_cast<int>(i);
      e.mask = masks[i];
      e.rng = Rng::Derive(Rng::Derive(req.seed, "rollout", masks[i]).Next(),
                          "rollout-k", static_cast<uint64_t>(k));
      todo.push_back(e);
    }
  }
  batch = std::max(1, batch);
  const int obs_size = kObservationPlanes * layout.num_cells;
  std::vector<float> obs(static_cast<size_t>(batch) * obs_size);
  std::vector<float> q(static_cast<size_t>(batch) * kNumActions);
  std::vector<int> active;
  size_t next = 0;
  auto start_next = [&]() {
    if (next >= todo.size()) return false;
    todo[next].state = Factory(layout, todo[next].mask).Initial();
    active.push_back(static_cast<int>(next++));
    return true;
  };
  while (static_cast<int>(active.size()) < batch && start_next()) {
  }
  while (!active.empty()) {
    const int b = static_cast<int>(active.size());
    for (int j = 0; j < b; ++j) {
      const Episode& e = todo[active[j]];
      Factory(layout, e.mask)
          .WriteObservation(e.state,
                            obs.data() + static_cast<size_t>(j) * obs_size);
    }
    net.Forward(
        absl::MakeConstSpan(obs.data(), static_cast<size_t>(b) * obs_size), b,
        absl::MakeSpan(q.data(), static_cast<size_t>(b) * kNumActions));
    std::vector<int> still;
    still.reserve(b);
    for (int j = 0; j < b; ++j) {
      Episode& e = todo[active[j]];
      const float* qs = q.data() + static_cast<size_t>(j) * kNumActions;
      const double v = MaxOf(qs);
      if (e.pending) {
        e.pvl_sum += std::max(0.0, e.last_r + req.gamma * v - e.last_q);
        e.pending = false;
      }
      bool finished = e.truncated;
      if (!finished) {
        int action = ArgMax(qs, kNumActions);
        if (!e.record && e.rng.UniformDouble() < req.epsilon) {
          action = static_cast<int>(e.rng.Uniform(kNumActions));
        }
        const StepResult r = Factory(layout, e.mask).Step(e.state, action);
        if (!e.record) {
          if (r.done && r.success) ++(*out)[e.index].rollout_successes;
          finished = r.done;
        } else {
          const double scaled = r.reward * req.reward_scale;
          e.value_sum += v;
          e.ret += e.discount * scaled;
          e.discount *= req.gamma;
          ++e.steps;
          if (r.done && r.success) {
            e.pvl_sum += std::max(0.0, scaled - qs[action]);
            finished = true;
          } else {
            e.pending = true;
            e.last_q = qs[action];
            e.last_r = scaled;
            // A truncation bootstraps: one more pass gives V(s_T).
            e.truncated = r.done;
          }
        }
      }
      if (!finished) {
        still.push_back(active[j]);
        continue;
      }
      if (e.record) {
        ScoreTerms& t = (*out)[e.index];
        t.pvl = e.pvl_sum / e.steps;
        t.mean_value = e.value_sum / e.steps;
        t.greedy_return = e.ret;
      }
    }
    active.swap(still);
    while (static_cast<int>(active.size()) < batch && start_next()) {
    }
  }
}

}  // namespace scoe
