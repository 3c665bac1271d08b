// The whole network: finite-difference gradients for parameters and inputs in
// both paddings, batching, determinism, config validation, and that the
// steady state allocates nothing.
#include "common/nn/network.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "common/base/rng.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/nn_helpers.h"

// Counts heap allocations made while g_count_mallocs is set, by interposing
// malloc over glibc's for the whole process (Eigen and operator new both end
// up here).
extern "C" void* __libc_malloc(size_t size);
namespace {

using ::scoe::testing::Dot;
using ::scoe::testing::RandomVector;
std::atomic<bool> g_count_mallocs{false};
std::atomic<int64_t> g_mallocs{0};
}  // namespace
extern "C" void* malloc(size_t size) {
  if (g_count_mallocs.load(std::memory_order_relaxed)) {
    g_mallocs.fetch_add(1, std::memory_order_relaxed);
  }
  return __libc_malloc(size);
}

namespace scoe::nn {
namespace {

using ::testing::HasSubstr;

// Observations like the smart factory's: one-hot and 0/1 planes.
std::vector<float> RandomObservations(Rng& rng, const NetworkConfig& c,
                                      int batch) {
  std::vector<float> obs(static_cast<size_t>(batch) * c.in_channels * c.height *
                         c.width);
  for (float& x : obs) x = rng.Bernoulli(0.3) ? 1.0f : 0.0f;
  return obs;
}

// Finite differences of `loss` in the coordinates `indices` of x. Within one
// ReLU activation pattern the loss is linear in any single weight or input,
// so a one-sided difference is exact up to float rounding (~1e-7 relative
// over h = 3e-4, i.e. ~1e-3 absolute); a kink crossed on one side spoils
// that side only. So the analytic value must match the forward, backward or
// central difference; a coordinate with kinks on both sides may miss, and up
// to 2% of them may.
void ExpectGradientMatches(const std::function<double()>& loss,
                           absl::Span<float> x,
                           absl::Span<const float> analytic,
                           const std::vector<int>& indices,
                           const std::string& what, float h) {
  const double base = loss();
  int misses = 0;
  double max_abs = 0.0;
  for (int i : indices) {
    const float saved = x[i];
    x[i] = saved + h;
    const double up = loss();
    const double hi = double{x[i]} - saved;
    x[i] = saved - h;
    const double down = loss();
    const double lo = double{saved} - x[i];
    x[i] = saved;
    const double forward = (up - base) / hi;
    const double backward = (base - down) / lo;
    const double central = (up - down) / (hi + lo);
    max_abs = std::max(max_abs, std::abs(central));
    auto near = [&](double numeric) {
      return std::abs(numeric - analytic[i]) <= 2e-3 + 1e-2 * std::abs(numeric);
    };
    if (!near(forward) && !near(backward) && !near(central)) {
      ++misses;
      std::cerr << what << " coordinate " << i << ": analytic " << analytic[i]
                << ", forward " << forward << ", backward " << backward
                << " (a miss)\n";
    }
  }
  EXPECT_LE(misses, static_cast<int>(indices.size() / 50)) << what;
  EXPECT_GT(max_abs, 1e-3) << what << ": gradient is trivially zero";
}

class NetworkGradientTest : public ::testing::TestWithParam<Padding> {};

TEST_P(NetworkGradientTest, ParamsAndInputsMatchFiniteDifferences) {
  NetworkConfig config;
  config.padding = GetParam();
  // Few units keep the test fast and make kinks near the evaluation point
  // rare; the shapes are those of SPEC 3.
  config.filters = 8;
  config.dense_units = 16;
  Network net(config);
  Rng rng(42);
  net.InitParams(rng, WeightInit::kHeUniform);
  // Non-zero biases, so the bias gradients are exercised off the origin.
  for (const ParamBlock& block : net.param_layout()) {
    if (block.name.find("bias") == std::string::npos) continue;
    for (int i = 0; i < block.size; ++i) {
      net.params()[block.offset + i] = 0.1f * (2.0f * rng.UniformFloat() - 1);
    }
  }
  const int batch = 1;
  std::vector<float> obs = RandomObservations(rng, config, batch);
  const std::vector<float> r = RandomVector(rng, batch * config.outputs);
  std::vector<float> q(batch * config.outputs);
  net.Forward(obs, batch, absl::MakeSpan(q));
  std::vector<float> input_grad(obs.size());
  net.Backward(r, batch, absl::MakeSpan(input_grad));
  const std::vector<float> grads(net.grads().begin(), net.grads().end());

  auto loss = [&] {
    net.Forward(obs, batch, absl::MakeSpan(q));
    return Dot(q, r);
  };
  // Every bias and output weight, and a sample of each kernel.
  std::vector<int> indices;
  for (const ParamBlock& block : net.param_layout()) {
    const bool all = block.size <= 200;
    for (int i = 0; i < block.size; ++i) {
      if (all || rng.Uniform(block.size) < 100)
        indices.push_back(block.offset + i);
    }
  }
  ExpectGradientMatches(loss, net.params(), grads, indices, "params", 3e-4f);

  std::vector<int> all_inputs(obs.size());
  for (size_t i = 0; i < obs.size(); ++i) all_inputs[i] = i;
  ExpectGradientMatches(loss, absl::MakeSpan(obs), input_grad, all_inputs,
                        "input", 3e-4f);
}

INSTANTIATE_TEST_SUITE_P(Paddings, NetworkGradientTest,
                         ::testing::Values(Padding::kValid, Padding::kSame));

TEST(NetworkTest, DefaultShapesFollowSpec) {
  Network net(NetworkConfig{});
  EXPECT_EQ(net.input_size(), 5 * 7 * 8);
  // 7x8 -> 5x6 -> 3x4 -> 1x2 with 64 filters, then 128, then 6.
  const int expected = (45 * 64 + 64) + 2 * (576 * 64 + 64) +
                       (2 * 64 * 128 + 128) + (128 * 6 + 6);
  EXPECT_EQ(net.num_params(), expected);
  EXPECT_EQ(net.grads().size(), static_cast<size_t>(expected));
  int offset = 0;
  for (const ParamBlock& block : net.param_layout()) {
    EXPECT_EQ(block.offset, offset) << block.name;
    offset += block.size;
  }
  EXPECT_EQ(offset, expected);
  EXPECT_EQ(net.param_layout().front().name, "conv0/kernel");
  EXPECT_EQ(net.param_layout().back().name, "output/bias");
  EXPECT_NEAR(net.forward_flops_per_sample(), 1.24e6, 0.01e6);
}

TEST(NetworkTest, BatchEqualsSeparateForwards) {
  for (Padding padding : {Padding::kValid, Padding::kSame}) {
    NetworkConfig config;
    config.padding = padding;
    Network net(config);
    Rng rng(1);
    net.InitParams(rng);
    const int batch = 37;
    const std::vector<float> obs = RandomObservations(rng, config, batch);
    std::vector<float> q(batch * config.outputs);
    net.Forward(obs, batch, absl::MakeSpan(q));
    std::vector<float> one(config.outputs);
    for (int b = 0; b < batch; ++b) {
      net.Forward(absl::MakeConstSpan(obs).subspan(b * net.input_size(),
                                                   net.input_size()),
                  1, absl::MakeSpan(one));
      for (int a = 0; a < config.outputs; ++a) {
        EXPECT_NEAR(q[b * config.outputs + a], one[a],
                    1e-5 * (1 + std::abs(one[a])))
            << "sample " << b;
      }
    }
  }
}

// Backward of a batch is the sum of the samples' gradients. 40 samples take
// more than one of Forward's chunks, so im2col is recomputed in Backward.
TEST(NetworkTest, LargeBatchGradientIsSumOfSampleGradients) {
  for (Padding padding : {Padding::kValid, Padding::kSame}) {
    NetworkConfig config;
    config.padding = padding;
    Network net(config);
    Rng rng(6);
    net.InitParams(rng);
    const int batch = 40;
    const std::vector<float> obs = RandomObservations(rng, config, batch);
    const std::vector<float> r = RandomVector(rng, batch * config.outputs);
    std::vector<float> q(batch * config.outputs);
    std::vector<float> input_grad(obs.size());
    net.Forward(obs, batch, absl::MakeSpan(q));
    net.Backward(r, batch, absl::MakeSpan(input_grad));
    const std::vector<float> whole(net.grads().begin(), net.grads().end());
    std::vector<double> sum(whole.size(), 0.0);
    std::vector<float> one(config.outputs), one_input_grad(net.input_size());
    for (int b = 0; b < batch; ++b) {
      net.Forward(absl::MakeConstSpan(obs).subspan(b * net.input_size(),
                                                   net.input_size()),
                  1, absl::MakeSpan(one));
      net.Backward(
          absl::MakeConstSpan(r).subspan(b * config.outputs, config.outputs), 1,
          absl::MakeSpan(one_input_grad));
      for (size_t i = 0; i < sum.size(); ++i) sum[i] += net.grads()[i];
      for (int i = 0; i < net.input_size(); ++i) {
        ASSERT_NEAR(input_grad[b * net.input_size() + i], one_input_grad[i],
                    1e-5 + 1e-4 * std::abs(one_input_grad[i]));
      }
    }
    double max_abs = 0;
    for (size_t i = 0; i < sum.size(); ++i) {
      max_abs = std::max(max_abs, std::abs(sum[i]));
      ASSERT_NEAR(whole[i], sum[i], 1e-4 + 1e-4 * std::abs(sum[i]))
          << "param " << i;
    }
    EXPECT_GT(max_abs, 0.1);
  }
}

TEST(NetworkTest, SameSeedGivesIdenticalParams) {
  Network a(NetworkConfig{}), b(NetworkConfig{}), c(NetworkConfig{});
  Rng ra(123), rb(123), rc(124);
  a.InitParams(ra);
  b.InitParams(rb);
  c.InitParams(rc);
  const std::vector<float> pa(a.params().begin(), a.params().end());
  const std::vector<float> pb(b.params().begin(), b.params().end());
  const std::vector<float> pc(c.params().begin(), c.params().end());
  EXPECT_EQ(pa, pb);
  EXPECT_NE(pa, pc);
  // Glorot-uniform bound of conv0: sqrt(6 / (9 * 5 + 9 * 64)); biases zero.
  const float limit = std::sqrt(6.0f / (45 + 576));
  const ParamBlock& k0 = a.param_layout()[0];
  const ParamBlock& b0 = a.param_layout()[1];
  float max_abs = 0;
  for (int i = 0; i < k0.size; ++i)
    max_abs = std::max(max_abs, std::abs(pa[i]));
  EXPECT_LE(max_abs, limit);
  EXPECT_GT(max_abs, 0.9f * limit);
  for (int i = 0; i < b0.size; ++i) EXPECT_EQ(pa[b0.offset + i], 0.0f);
}

TEST(NetworkTest, CopyParamsFromMakesIdenticalOutputs) {
  Network a(NetworkConfig{}), b(NetworkConfig{});
  Rng rng(9);
  a.InitParams(rng);
  b.CopyParamsFrom(a);
  const std::vector<float> obs = RandomObservations(rng, a.config(), 4);
  std::vector<float> qa(24), qb(24);
  a.Forward(obs, 4, absl::MakeSpan(qa));
  b.Forward(obs, 4, absl::MakeSpan(qb));
  EXPECT_EQ(qa, qb);
  Network c = a;
  std::vector<float> qc(24);
  c.Forward(obs, 4, absl::MakeSpan(qc));
  EXPECT_EQ(qa, qc);
}

TEST(NetworkTest, BackwardOverwritesGradients) {
  Network net(NetworkConfig{});
  Rng rng(2);
  net.InitParams(rng);
  const std::vector<float> obs = RandomObservations(rng, net.config(), 3);
  const std::vector<float> r = RandomVector(rng, 18);
  std::vector<float> q(18);
  net.Forward(obs, 3, absl::MakeSpan(q));
  net.Backward(r, 3);
  const std::vector<float> first(net.grads().begin(), net.grads().end());
  net.Backward(r, 3);
  EXPECT_EQ(first, std::vector<float>(net.grads().begin(), net.grads().end()));
}

TEST(NetworkTest, SteadyStateDoesNotAllocate) {
  for (Padding padding : {Padding::kValid, Padding::kSame}) {
    NetworkConfig config;
    config.padding = padding;
    Network online(config), target(config);
    Rng rng(4);
    online.InitParams(rng);
    target.CopyParamsFrom(online);
    Adam adam(online.num_params(), AdamConfig{});
    const std::vector<float> obs = RandomObservations(rng, config, 64);
    std::vector<float> q(64 * 6), grad(64 * 6), targets(64, 0.5f);
    std::vector<int> actions(64, 2);
    auto step = [&](int batch) {
      auto o = absl::MakeConstSpan(obs).subspan(0, batch * 280);
      auto qs = absl::MakeSpan(q).subspan(0, batch * 6);
      auto gs = absl::MakeSpan(grad).subspan(0, batch * 6);
      target.Forward(o, batch, qs);
      online.Forward(o, batch, qs);
      SelectedActionMse(qs, batch, 6,
                        absl::MakeConstSpan(actions).subspan(0, batch),
                        absl::MakeConstSpan(targets).subspan(0, batch), gs);
      online.Backward(gs, batch);
      adam.Step(online.params(), online.grads());
    };
    step(64);  // grows the workspaces to the largest batch
    g_mallocs = 0;
    g_count_mallocs = true;
    for (int batch : {64, 1, 32, 7, 64}) step(batch);
    g_count_mallocs = false;
    EXPECT_EQ(g_mallocs.load(), 0);
  }
}

TEST(ValidateNetworkConfigTest, AcceptsSpecDefaultsAndSamePadding) {
  EXPECT_TRUE(ValidateNetworkConfig(NetworkConfig{}).ok());
  NetworkConfig same;
  same.padding = Padding::kSame;
  same.conv_layers = 10;
  EXPECT_TRUE(ValidateNetworkConfig(same).ok());
}

TEST(ValidateNetworkConfigTest, NamesFieldAndRange) {
  NetworkConfig c;
  c.conv_layers = 4;  // 'valid': 7x8 -> 5x6 -> 3x4 -> 1x2 -> nothing
  absl::Status s = ValidateNetworkConfig(c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("conv_layers"));
  EXPECT_THAT(s.message(), HasSubstr("conv_layers <= 3"));

  c = NetworkConfig{};
  c.filters = 0;
  s = ValidateNetworkConfig(c);
  EXPECT_THAT(s.message(), HasSubstr("filters"));
  EXPECT_THAT(s.message(), HasSubstr("[1, 4096]"));

  c = NetworkConfig{};
  c.kernel = 9;  // larger than the 7x8 map with 'valid' padding
  EXPECT_FALSE(ValidateNetworkConfig(c).ok());

  c = NetworkConfig{};
  c.outputs = -1;
  EXPECT_THAT(ValidateNetworkConfig(c).message(), HasSubstr("outputs"));
}

TEST(NetworkTest, NoConvLayersIsADenseNetwork) {
  NetworkConfig config;
  config.conv_layers = 0;
  config.dense_units = 8;
  Network net(config);
  EXPECT_EQ(net.num_params(), (280 * 8 + 8) + (8 * 6 + 6));
  Rng rng(8);
  net.InitParams(rng);
  const std::vector<float> obs = RandomObservations(rng, config, 2);
  std::vector<float> q(12), input_grad(obs.size());
  net.Forward(obs, 2, absl::MakeSpan(q));
  net.Backward(RandomVector(rng, 12), 2, absl::MakeSpan(input_grad));
  double norm = 0;
  for (float g : input_grad) norm += std::abs(g);
  EXPECT_GT(norm, 0.0);
}

}  // namespace
}  // namespace scoe::nn
