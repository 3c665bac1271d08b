// Adam (Kingma & Ba 2015) over one flat parameter vector, in the form Keras
// and TensorFlow use: the bias correction folded into the step size,
//   lr_t = lr * sqrt(1 - beta2^t) / (1 - beta1^t),
//   p -= lr_t * m / (sqrt(v) + epsilon).
// epsilon defaults to Keras' 1e-7, as the paper used Keras-era tools
// (PyTorch's default is 1e-8 and adds it to sqrt(v_hat) instead).
// Not thread-safe.
#ifndef SCOE_COMMON_NN_ADAM_H_
#define SCOE_COMMON_NN_ADAM_H_

#include <Eigen/Core>
#include <cstdint>

#include "absl/types/span.h"

namespace scoe::nn {

struct AdamConfig {
  float learning_rate = 0.001f;
  float beta1 = 0.9f;    // decay of the first-moment estimate
  float beta2 = 0.999f;  // decay of the second-moment estimate
  float epsilon = 1e-7f;
};

class Adam {
 public:
  Adam(int num_params, const AdamConfig& config);

  // One bias-corrected update; params and grads have num_params floats.
  void Step(absl::Span<float> params, absl::Span<const float> grads);

  // State, for save/restore.
  absl::Span<float> m() { return absl::MakeSpan(m_.data(), m_.size()); }
  absl::Span<float> v() { return absl::MakeSpan(v_.data(), v_.size()); }
  absl::Span<const float> m() const {
    return absl::MakeConstSpan(m_.data(), m_.size());
  }
  absl::Span<const float> v() const {
    return absl::MakeConstSpan(v_.data(), v_.size());
  }
  int64_t step() const { return step_; }  // updates done so far
  void set_step(int64_t step) { step_ = step; }
  const AdamConfig& config() const { return config_; }

 private:
  AdamConfig config_;
  Eigen::VectorXf m_;
  Eigen::VectorXf v_;
  int64_t step_ = 0;
};

}  // namespace scoe::nn

#endif  // SCOE_COMMON_NN_ADAM_H_
