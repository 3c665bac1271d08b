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
  Eigen::Map<Eigen::ArrayXf> p(params.data(), params.size());
  Eigen::Map<const Eigen::ArrayXf> g(grads.data(), grads.size());
  auto m = m_.array();
  auto v = v_.array();
  m = b1 * m + (1.0f - b1) * g;
  v = b2 * v + (1.0f - b2) * g.square();
  p -= lr_t * m / (v.sqrt() + eps);
}

}  // namespace scoe::nn
