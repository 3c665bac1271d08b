// SelectedActionMse: value and gradient on a hand-worked batch.
#include "common/nn/loss.h"

#include <vector>

#include "gtest/gtest.h"

namespace scoe::nn {
namespace {

TEST(SelectedActionMseTest, ValueAndGradient) {
  // batch 2, outputs 3.
  const std::vector<float> q = {1.0f, 2.0f, 3.0f, -1.0f, 0.5f, 4.0f};
  const std::vector<int> actions = {1, 2};
  const std::vector<float> targets = {1.5f, 1.0f};
  std::vector<float> grad(6, 99.0f);
  const float loss =
      SelectedActionMse(q, 2, 3, actions, targets, absl::MakeSpan(grad));
  // Errors: 2 - 1.5 = 0.5 and 4 - 1 = 3; loss = (0.25 + 9) / 2.
  EXPECT_FLOAT_EQ(loss, 4.625f);
  // d/dq = 2 * error / batch at the chosen action, zero elsewhere.
  const std::vector<float> expected = {0.0f, 0.5f, 0.0f, 0.0f, 0.0f, 3.0f};
  EXPECT_EQ(grad, expected);
}

TEST(SelectedActionMseTest, ZeroErrorGivesZeroLossAndGradient) {
  const std::vector<float> q = {0.25f, -3.0f};
  std::vector<float> grad(2, 1.0f);
  EXPECT_EQ(SelectedActionMse(q, 1, 2, std::vector<int>{1},
                              std::vector<float>{-3.0f}, absl::MakeSpan(grad)),
            0.0f);
  EXPECT_EQ(grad, (std::vector<float>{0.0f, 0.0f}));
}

}  // namespace
}  // namespace scoe::nn
