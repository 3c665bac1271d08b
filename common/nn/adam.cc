// See adam.h.
#include "common/nn/adam.h"

#include <cmath>

#include "absl/base/internal/raw_logging.h"

namespace scoe::nn {

Adam::Adam(int num_params, const AdamConfig& config)
    : config_(config),
      m_(Eigen::VectorXf::Zero(num_params)),
      v_(Eigen::VectorXf::Zero(num_params)) {
  ABSL_RAW_CHECK(num_params >= 0, "Adam: negative num_params");
}

void Adam::Step(absl::Span<float> params, absl::Span<const float> grads) {
  ABSL_RAW_CHECK(params.size() == static_cast<size_t>(m_.size()) &&
                     grads.size() == static_cast<size_t>(m_.size()),
                 "Adam::Step: size differs from num_params");
  ++step_;
  // The corrections in double: beta^t of float would lose digits early.
  const double t = static_cast<double>(step_);
  const double correction =
      std::sqrt(1.0 - std::pow(double{config_.beta2}, t)) /
      (1.0 - std::pow(double{config_.beta1}, t));
  const float lr_t = static_cast<float>(config_.learning_rate * correction);
  const float b1 = config_.beta1, b2 = config_.beta2, eps = config_.epsilon;
  // One explicit operation per rounding, in this order, on every path (the
  // build compiles with -ffp-contract=off, so nothing here becomes an FMA).
  float* __restrict p = params.data();
  const float* __restrict g = grads.data();
  float* __restrict m = m_.data();
  float* __restrict v = v_.data();
  const float one_minus_b1 = 1.0f - b1, one_minus_b2 = 1.0f - b2;
  const size_t n = params.size();
  for (size_t i = 0; i < n; ++i) {
    m[i] = b1 * m[i] + one_minus_b1 * g[i];
    v[i] = b2 * v[i] + one_minus_b2 * (g[i] * g[i]);
    p[i] = p[i] - lr_t * m[i] / (std::sqrt(v[i]) + eps);
  }
}

}  // namespace scoe::nn
