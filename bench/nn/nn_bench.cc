// Micro-benchmarks of the Q-network on one thread: forward passes at the
// evaluator's and the actor's batch sizes, one DQN training step at the
// learner's minibatch, the forward pass on each kernel path, our GEMM and
// Eigen's on the same shapes, and the core's peak FMA rate, all measured in
// the same run (bench/peer/run.sh turns these into ratios against PyTorch).
#include <Eigen/Dense>
#include <vector>

#include "bench/nn/peak_fma.h"
#include "benchmark/benchmark.h"
#include "common/base/rng.h"
#include "common/nn/gemm.h"
#include "common/nn/network.h"
#include "common/nn/numerics.h"

namespace scoe::nn {
namespace {

// Observation-like input: plane 0 a one-hot (the agent's cell), the other
// planes sparse 0/1 maps.
std::vector<float> Observations(const NetworkConfig& c, int batch,
                                uint64_t seed) {
  Rng rng(seed);
  const int plane = c.height * c.width;
  std::vector<float> obs(static_cast<size_t>(batch) * c.in_channels * plane,
                         0.0f);
  for (int b = 0; b < batch; ++b) {
    float* o = obs.data() + static_cast<size_t>(b) * c.in_channels * plane;
    o[rng.Uniform(plane)] = 1.0f;
    for (int i = plane; i < c.in_channels * plane; ++i) {
      o[i] = rng.Bernoulli(0.2) ? 1.0f : 0.0f;
    }
  }
  return obs;
}

NetworkConfig ConfigFor(int64_t padding) {
  NetworkConfig config;
  config.padding = padding == 0 ? Padding::kValid : Padding::kSame;
  return config;
}

void SetRates(benchmark::State& state, double flops_per_iteration, int batch) {
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["GFLOPS"] =
      benchmark::Counter(flops_per_iteration * 1e-9 * state.iterations(),
                         benchmark::Counter::kIsRate);
}

// Args: padding (0 valid, 1 same), batch.
void BM_Forward(benchmark::State& state) {
  const NetworkConfig config = ConfigFor(state.range(0));
  const int batch = static_cast<int>(state.range(1));
  Network net(config);
  Rng rng(1);
  net.InitParams(rng);
  const std::vector<float> obs = Observations(config, batch, 2);
  std::vector<float> q(static_cast<size_t>(batch) * config.outputs);
  net.Forward(obs, batch, absl::MakeSpan(q));  // grows the workspaces
  for (auto _ : state) {
    net.Forward(obs, batch, absl::MakeSpan(q));
    benchmark::DoNotOptimize(q.data());
    benchmark::ClobberMemory();
  }
  SetRates(state, net.forward_flops_per_sample() * batch, batch);
}
BENCHMARK(BM_Forward)
    ->ArgNames({"same", "batch"})
    ->ArgsProduct({{0, 1}, {1, 32, 500}});

// One DQN step: target net on s', online net on s, loss, backward, Adam.
// Args: padding, batch. items = training steps.
void BM_TrainStep(benchmark::State& state) {
  const NetworkConfig config = ConfigFor(state.range(0));
  const int batch = static_cast<int>(state.range(1));
  Network online(config);
  Rng rng(3);
  online.InitParams(rng);
  Network target(config);
  target.CopyParamsFrom(online);
  AdamConfig adam_config;
  adam_config.learning_rate = 1e-4f;  // small, so the net stays in range
  Adam adam(online.num_params(), adam_config);
  const std::vector<float> obs = Observations(config, batch, 4);
  const std::vector<float> next_obs = Observations(config, batch, 5);
  std::vector<int> actions(batch);
  std::vector<float> rewards(batch);
  for (int b = 0; b < batch; ++b) {
    actions[b] = static_cast<int>(rng.Uniform(config.outputs));
    rewards[b] = rng.Bernoulli(0.1) ? 1.0f : 0.0f;
  }
  const size_t qn = static_cast<size_t>(batch) * config.outputs;
  std::vector<float> q(qn), next_q(qn), grad(qn), targets(batch);
  auto step = [&] {
    target.Forward(next_obs, batch, absl::MakeSpan(next_q));
    for (int b = 0; b < batch; ++b) {
      float best = next_q[static_cast<size_t>(b) * config.outputs];
      for (int a = 1; a < config.outputs; ++a) {
        best =
            std::max(best, next_q[static_cast<size_t>(b) * config.outputs + a]);
      }
      targets[b] = rewards[b] + 0.95f * best;
    }
    online.Forward(obs, batch, absl::MakeSpan(q));
    const float loss = SelectedActionMse(q, batch, config.outputs, actions,
                                         targets, absl::MakeSpan(grad));
    online.Backward(grad, batch);
    adam.Step(online.params(), online.grads());
    benchmark::DoNotOptimize(loss);
  };
  step();
  for (auto _ : state) {
    step();
    benchmark::ClobberMemory();
  }
  SetRates(state, 4.0 * online.forward_flops_per_sample() * batch, 1);
}
BENCHMARK(BM_TrainStep)
    ->ArgNames({"same", "batch"})
    ->ArgsProduct({{0, 1}, {32}});

// The forward pass on one kernel path. Args: path (0 generic, 1 avx2,
// 2 avx512), batch ('valid').
void BM_ForwardPath(benchmark::State& state) {
  const KernelPath path = static_cast<KernelPath>(state.range(0));
  const KernelPath saved = ActiveKernelPath();
  if (!SetKernelPath(path).ok()) {
    state.SkipWithError("kernel path not supported by this CPU");
    for (auto _ : state) {
    }
    return;
  }
  const NetworkConfig config = ConfigFor(0);
  const int batch = static_cast<int>(state.range(1));
  Network net(config);
  Rng rng(1);
  net.InitParams(rng);
  const std::vector<float> obs = Observations(config, batch, 2);
  std::vector<float> q(static_cast<size_t>(batch) * config.outputs);
  net.Forward(obs, batch, absl::MakeSpan(q));
  for (auto _ : state) {
    net.Forward(obs, batch, absl::MakeSpan(q));
    benchmark::DoNotOptimize(q.data());
    benchmark::ClobberMemory();
  }
  SetRates(state, net.forward_flops_per_sample() * batch, batch);
  (void)SetKernelPath(saved);
}
BENCHMARK(BM_ForwardPath)
    ->ArgNames({"path", "batch"})
    ->ArgsProduct({{0, 1, 2}, {500}});

// Our GEMM (gemm.h) on the active path, C = A * B, m x k times k x n.
void BM_Gemm(benchmark::State& state) {
  const int m = state.range(0), k = state.range(1), n = state.range(2);
  const Eigen::MatrixXf a = Eigen::MatrixXf::Random(m, k);
  const Eigen::MatrixXf b = Eigen::MatrixXf::Random(k, n);
  Eigen::MatrixXf c(m, n);
  GemmWorkspace ws;
  for (auto _ : state) {
    ws.Gemm(Op::kNormal, Op::kNormal, m, n, k, a.data(), m, b.data(), k,
            c.data(), m, /*accumulate=*/false);
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  SetRates(state, 2.0 * m * k * n, 1);
}
BENCHMARK(BM_Gemm)
    ->ArgNames({"m", "k", "n"})
    ->Args({512, 512, 512})
    ->Args({64, 576, 6000});

// The core's peak: independent FMA chains in registers. Arg: vector bits.
void BM_PeakFma(benchmark::State& state) {
  const bool avx512 = state.range(0) == 512;
  if (!KernelPathSupported(avx512 ? KernelPath::kAvx512 : KernelPath::kAvx2)) {
    state.SkipWithError("instruction set not supported by this CPU");
    for (auto _ : state) {
    }
    return;
  }
  constexpr long kIterations = 1 << 20;
  for (auto _ : state) {
    benchmark::DoNotOptimize(avx512 ? PeakFmaAvx512(kIterations)
                                    : PeakFmaAvx2(kIterations));
  }
  SetRates(state,
           (avx512 ? kPeakFmaFlopsAvx512 : kPeakFmaFlopsAvx2) * kIterations, 1);
}
BENCHMARK(BM_PeakFma)->ArgName("bits")->Arg(512)->Arg(256);

// Eigen's own product C = A * B (m x k times k x n), the single-core
// roofline. 64 x 576 x 6000 is the second conv layer's GEMM at batch 500
// ('valid').
void BM_EigenGemm(benchmark::State& state) {
  const int m = state.range(0), k = state.range(1), n = state.range(2);
  const Eigen::MatrixXf a = Eigen::MatrixXf::Random(m, k);
  const Eigen::MatrixXf b = Eigen::MatrixXf::Random(k, n);
  Eigen::MatrixXf c(m, n);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  SetRates(state, 2.0 * m * k * n, 1);
}
BENCHMARK(BM_EigenGemm)
    ->ArgNames({"m", "k", "n"})
    ->Args({512, 512, 512})
    ->Args({64, 576, 6000});

}  // namespace
}  // namespace scoe::nn

BENCHMARK_MAIN();
