// Adam against a hand-computed two-step update, and its save/restore state.
#include "common/nn/adam.h"

#include <vector>

#include "gtest/gtest.h"

namespace scoe::nn {
namespace {

TEST(AdamTest, TwoStepsMatchHandComputedUpdate) {
  AdamConfig config;
  config.learning_rate = 0.1f;
  Adam adam(3, config);
  std::vector<float> p = {1.0f, -2.0f, 0.5f};

  // Step 1: m = 0.1 g, v = 0.001 g^2, lr_1 = 0.1 * sqrt(0.001) / 0.1, so each
  // parameter with g != 0 moves by lr * sign(g) (up to epsilon); g = 0 stays.
  adam.Step(absl::MakeSpan(p), std::vector<float>{0.5f, -1.0f, 0.0f});
  EXPECT_EQ(adam.step(), 1);
  EXPECT_NEAR(p[0], 0.9f, 1e-5);
  EXPECT_NEAR(p[1], -1.9f, 1e-5);
  EXPECT_EQ(p[2], 0.5f);
  EXPECT_NEAR(adam.m()[0], 0.05f, 1e-7);
  EXPECT_NEAR(adam.v()[1], 0.001f, 2e-8);  // 1 - 0.999f rounds

  // Step 2, g = (-0.25, 2, 3): m = (0.02, 0.11, 0.3),
  // v = (3.1225e-4, 4.999e-3, 9e-3), lr_2 = 0.1 * sqrt(1 - 0.999^2) / 0.19.
  adam.Step(absl::MakeSpan(p), std::vector<float>{-0.25f, 2.0f, 3.0f});
  EXPECT_EQ(adam.step(), 2);
  EXPECT_NEAR(adam.m()[1], 0.11f, 1e-7);
  EXPECT_NEAR(adam.v()[2], 0.009f, 2e-7);
  EXPECT_NEAR(p[0], 0.87336708f, 2e-6);
  EXPECT_NEAR(p[1], -1.93661062f, 2e-6);
  EXPECT_NEAR(p[2], 0.42558640f, 2e-6);
}

TEST(AdamTest, RestoredStateContinuesIdentically) {
  AdamConfig config;
  Adam a(2, config);
  std::vector<float> pa = {0.3f, -0.7f};
  const std::vector<float> g1 = {0.1f, 0.2f}, g2 = {-0.3f, 0.05f};
  a.Step(absl::MakeSpan(pa), g1);

  Adam b(2, config);
  std::copy(a.m().begin(), a.m().end(), b.m().begin());
  std::copy(a.v().begin(), a.v().end(), b.v().begin());
  b.set_step(a.step());
  std::vector<float> pb = pa;
  a.Step(absl::MakeSpan(pa), g2);
  b.Step(absl::MakeSpan(pb), g2);
  EXPECT_EQ(pa, pb);
  EXPECT_EQ(b.config().epsilon, 1e-7f);
}

}  // namespace
}  // namespace scoe::nn
