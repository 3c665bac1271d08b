// The bit-identity contract of the kernels (gemm.h, numerics.h), compared
// byte for byte: every GEMM equals a plain std::fma chain over k on every
// kernel path (AVX-512, AVX2, plain C++); the network's forward pass gives
// each row the same bytes at every batch size; and forward, backward and
// whole training steps give the same bytes on every path.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "common/base/rng.h"
#include "common/nn/gemm.h"
#include "common/nn/network.h"
#include "common/nn/numerics.h"
#include "gtest/gtest.h"
#include "tests/testing/nn_helpers.h"

namespace scoe::nn {
namespace {

using ::scoe::testing::RandomVector;

constexpr KernelPath kAllPaths[] = {KernelPath::kGeneric, KernelPath::kAvx2,
                                    KernelPath::kAvx512};
constexpr int kBatches[] = {1, 3, 7, 32, 64, 500};

std::vector<KernelPath> SupportedPaths() {
  std::vector<KernelPath> paths;
  for (KernelPath p : kAllPaths) {
    if (KernelPathSupported(p)) paths.push_back(p);
  }
  return paths;
}

// Restores the path chosen at start-up when a test ends.
class KernelsTest : public ::testing::Test {
 protected:
  void SetUp() override { saved_ = ActiveKernelPath(); }
  void TearDown() override { ASSERT_TRUE(SetKernelPath(saved_).ok()); }
  void Use(KernelPath p) {
    ASSERT_TRUE(SetKernelPath(p).ok()) << KernelPathName(p);
  }

 private:
  KernelPath saved_ = KernelPath::kGeneric;
};

bool SameBytes(const float* a, const float* b, size_t n) {
  return std::memcmp(a, b, n * sizeof(float)) == 0;
}

// The first index where the bytes differ, for the failure message.
std::string FirstDifference(const std::vector<float>& a,
                            const std::vector<float>& b) {
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) {
      return "index " + std::to_string(i) + ": " + std::to_string(a[i]) +
             " vs " + std::to_string(b[i]);
    }
  }
  return a.size() == b.size() ? "none" : "sizes differ";
}

struct GemmCase {
  Op op_a, op_b;
  int m, n, k;
  bool accumulate, bias, relu;
};

// The contract of gemm.h written as plainly as possible.
std::vector<float> ReferenceGemm(const GemmCase& g, const std::vector<float>& a,
                                 const std::vector<float>& b,
                                 const std::vector<float>& c0,
                                 const std::vector<float>& bias) {
  const int lda = g.op_a == Op::kNormal ? g.m : g.k;
  const int ldb = g.op_b == Op::kNormal ? g.k : g.n;
  std::vector<float> c = c0;
  for (int j = 0; j < g.n; ++j) {
    for (int i = 0; i < g.m; ++i) {
      float acc = g.accumulate ? c0[i + j * g.m] : 0.0f;
      for (int p = 0; p < g.k; ++p) {
        const float aip =
            g.op_a == Op::kNormal ? a[i + p * lda] : a[p + i * lda];
        const float bpj =
            g.op_b == Op::kNormal ? b[p + j * ldb] : b[j + p * ldb];
        acc = std::fma(aip, bpj, acc);
      }
      if (g.bias) acc = acc + bias[i];
      if (g.relu) acc = acc > 0.0f ? acc : 0.0f;
      c[i + j * g.m] = acc;
    }
  }
  return c;
}

TEST_F(KernelsTest, GemmEqualsTheFmaChainOnEveryPath) {
  Rng rng(11);
  std::vector<GemmCase> cases;
  // Ragged and full tiles in every dimension, one and several k blocks,
  // every operand order; plus the network's own shapes.
  for (int m : {1, 6, 31, 32, 33, 64, 130}) {
    for (int n : {1, 5, 12, 13, 30, 389}) {
      for (int k : {1, 45, 321, 700}) {
        const Op op_a = rng.Bernoulli(0.5) ? Op::kNormal : Op::kTransposed;
        const Op op_b = rng.Bernoulli(0.5) ? Op::kNormal : Op::kTransposed;
        cases.push_back({op_a, op_b, m, n, k, rng.Bernoulli(0.3),
                         rng.Bernoulli(0.5), rng.Bernoulli(0.5)});
      }
    }
  }
  cases.push_back({Op::kNormal, Op::kNormal, 64, 384, 576, false, true, true});
  cases.push_back(
      {Op::kNormal, Op::kTransposed, 64, 576, 384, false, false, false});
  cases.push_back(
      {Op::kTransposed, Op::kNormal, 576, 384, 64, false, false, false});
  cases.push_back({Op::kNormal, Op::kNormal, 64, 1, 576, true, true, false});
  const std::vector<KernelPath> paths = SupportedPaths();
  GemmWorkspace ws;
  for (const GemmCase& g : cases) {
    const std::vector<float> a = RandomVector(rng, size_t{1} * g.m * g.k);
    const std::vector<float> b = RandomVector(rng, size_t{1} * g.k * g.n);
    const std::vector<float> c0 = RandomVector(rng, size_t{1} * g.m * g.n);
    const std::vector<float> bias = RandomVector(rng, g.m);
    const std::vector<float> want = ReferenceGemm(g, a, b, c0, bias);
    for (KernelPath p : paths) {
      Use(p);
      std::vector<float> c = c0;
      ws.Gemm(g.op_a, g.op_b, g.m, g.n, g.k, a.data(),
              g.op_a == Op::kNormal ? g.m : g.k, b.data(),
              g.op_b == Op::kNormal ? g.k : g.n, c.data(), g.m, g.accumulate,
              g.bias ? bias.data() : nullptr, g.relu);
      ASSERT_TRUE(SameBytes(c.data(), want.data(), c.size()))
          << KernelPathName(p) << " m=" << g.m << " n=" << g.n << " k=" << g.k
          << " first difference at " << FirstDifference(c, want);
    }
  }
}

TEST_F(KernelsTest, RowSumsAddColumnsInOrder) {
  Rng rng(12);
  const int m = 70, n = 333;
  const std::vector<float> x = RandomVector(rng, size_t{1} * m * n);
  std::vector<float> sums(m);
  RowSums(x.data(), m, n, m, sums.data());
  for (int i = 0; i < m; ++i) {
    float s = 0.0f;
    for (int j = 0; j < n; ++j) s = s + x[i + j * m];
    EXPECT_EQ(std::memcmp(&s, &sums[i], sizeof(float)), 0) << "row " << i;
  }
}

// Observations like the smart factory's: one-hot and 0/1 planes, plus a few
// fractional values so that no product is exact by accident.
std::vector<float> Observations(Rng& rng, const NetworkConfig& c, int batch) {
  std::vector<float> obs(static_cast<size_t>(batch) * c.in_channels * c.height *
                         c.width);
  for (float& x : obs) {
    x = rng.Bernoulli(0.3) ? 1.0f : 0.0f;
    if (rng.Bernoulli(0.05)) x = rng.UniformFloat();
  }
  return obs;
}

NetworkConfig Config(Padding padding) {
  NetworkConfig c;
  c.padding = padding;
  return c;
}

struct PassResult {
  std::vector<float> q, grads, input_grad;
};

// Forward and backward of `net` on the first `batch` rows of obs/dq.
PassResult Pass(Network& net, const std::vector<float>& obs,
                const std::vector<float>& dq, int batch) {
  const int outputs = net.config().outputs;
  PassResult r;
  r.q.resize(static_cast<size_t>(batch) * outputs);
  r.input_grad.resize(static_cast<size_t>(batch) * net.input_size());
  net.Forward(absl::MakeConstSpan(obs.data(), r.input_grad.size()), batch,
              absl::MakeSpan(r.q));
  net.Backward(absl::MakeConstSpan(dq.data(), r.q.size()), batch,
               absl::MakeSpan(r.input_grad));
  r.grads.assign(net.grads().begin(), net.grads().end());
  return r;
}

class NetworkBitsTest : public KernelsTest,
                        public ::testing::WithParamInterface<Padding> {};

// Each row's Q-values and input gradient are a function of that row alone:
// the same bytes at every batch size, on every path; and the parameter
// gradients of one batch are the same bytes on every path.
TEST_P(NetworkBitsTest, RowsAgreeAcrossBatchSizesAndPaths) {
  const NetworkConfig config = Config(GetParam());
  Network net(config);
  Rng rng(13);
  net.InitParams(rng);
  const int max_batch = 500;
  const std::vector<float> obs = Observations(rng, config, max_batch);
  const std::vector<float> dq =
      RandomVector(rng, size_t{1} * max_batch * config.outputs);
  const std::vector<KernelPath> paths = SupportedPaths();
  Use(paths.front());
  const PassResult whole = Pass(net, obs, dq, max_batch);
  std::vector<PassResult> first;  // per batch size, on paths.front()
  for (KernelPath p : paths) {
    Use(p);
    for (size_t bi = 0; bi < std::size(kBatches); ++bi) {
      const int batch = kBatches[bi];
      const PassResult r = Pass(net, obs, dq, batch);
      EXPECT_TRUE(SameBytes(r.q.data(), whole.q.data(), r.q.size()))
          << KernelPathName(p) << " batch " << batch << " Q-values";
      EXPECT_TRUE(SameBytes(r.input_grad.data(), whole.input_grad.data(),
                            r.input_grad.size()))
          << KernelPathName(p) << " batch " << batch << " input gradient";
      if (p == paths.front()) {
        first.push_back(r);
      } else {
        EXPECT_TRUE(
            r.grads == first[bi].grads &&
            SameBytes(r.grads.data(), first[bi].grads.data(), r.grads.size()))
            << KernelPathName(p) << " vs " << KernelPathName(paths.front())
            << " batch " << batch << " parameter gradients, first difference "
            << FirstDifference(r.grads, first[bi].grads);
      }
    }
  }
}

// A DQN step (target forward, online forward, TD targets, loss, backward,
// Adam) repeated: the parameters after it are the same bytes on every path.
TEST_P(NetworkBitsTest, TrainingStepsAgreeAcrossPaths) {
  const NetworkConfig config = Config(GetParam());
  const std::vector<KernelPath> paths = SupportedPaths();
  std::vector<std::vector<float>> finals;
  for (KernelPath p : paths) {
    Use(p);
    Rng rng(14);
    Network online(config);
    online.InitParams(rng);
    Network target(config);
    target.CopyParamsFrom(online);
    AdamConfig adam_config;
    adam_config.learning_rate = 1e-3f;
    Adam adam(online.num_params(), adam_config);
    const int outputs = config.outputs;
    for (int step = 0; step < 4; ++step) {
      const int batch = kBatches[step % std::size(kBatches)] + 31;
      const std::vector<float> s = Observations(rng, config, batch);
      const std::vector<float> s2 = Observations(rng, config, batch);
      std::vector<int> actions(batch);
      std::vector<float> targets(batch);
      for (int b = 0; b < batch; ++b) {
        actions[b] = static_cast<int>(rng.Uniform(outputs));
      }
      std::vector<float> q(static_cast<size_t>(batch) * outputs), q2(q.size()),
          grad(q.size());
      target.Forward(s2, batch, absl::MakeSpan(q2));
      for (int b = 0; b < batch; ++b) {
        float best = q2[static_cast<size_t>(b) * outputs];
        for (int a = 1; a < outputs; ++a) {
          best = std::max(best, q2[static_cast<size_t>(b) * outputs + a]);
        }
        targets[b] = (rng.Bernoulli(0.1) ? 100.0f : -1.0f) + 0.95f * best;
      }
      online.Forward(s, batch, absl::MakeSpan(q));
      SelectedActionMse(q, batch, outputs, actions, targets,
                        absl::MakeSpan(grad));
      online.Backward(grad, batch);
      adam.Step(online.params(), online.grads());
    }
    std::vector<float> all(online.params().begin(), online.params().end());
    all.insert(all.end(), adam.m().begin(), adam.m().end());
    all.insert(all.end(), adam.v().begin(), adam.v().end());
    finals.push_back(std::move(all));
  }
  for (size_t i = 1; i < paths.size(); ++i) {
    EXPECT_TRUE(SameBytes(finals[i].data(), finals[0].data(), finals[0].size()))
        << KernelPathName(paths[i]) << " vs " << KernelPathName(paths[0])
        << ": first difference at " << FirstDifference(finals[i], finals[0]);
  }
}

INSTANTIATE_TEST_SUITE_P(Paddings, NetworkBitsTest,
                         ::testing::Values(Padding::kValid, Padding::kSame),
                         [](const auto& info) {
                           return info.param == Padding::kValid ? "valid"
                                                                : "same";
                         });

TEST_F(KernelsTest, EveryPathHasTheSameFingerprint) {
  const std::vector<KernelPath> paths = SupportedPaths();
  Use(paths.front());
  const std::string want = NumericsFingerprint();
  EXPECT_EQ(want.rfind(kNumericsVersion, 0), 0u) << want;
  for (KernelPath p : paths) {
    Use(p);
    EXPECT_EQ(NumericsFingerprint(), want) << KernelPathName(p);
  }
}

TEST_F(KernelsTest, ThisMachineTestsMoreThanOnePath) {
  // The x86-64 machines this project builds on have at least AVX2; a test
  // run that compares the plain path with nothing proves nothing.
  EXPECT_GE(SupportedPaths().size(), 2u);
}

}  // namespace
}  // namespace scoe::nn
