// See loss.h.
#include "common/nn/loss.h"

#include <algorithm>

#include "absl/base/internal/raw_logging.h"

namespace scoe::nn {

float SelectedActionMse(absl::Span<const float> q, int batch, int outputs,
                        absl::Span<const int> actions,
                        absl::Span<const float> targets,
                        absl::Span<float> grad) {
  ABSL_RAW_CHECK(batch >= 1 && outputs >= 1, "SelectedActionMse: empty batch");
  const size_t n = static_cast<size_t>(batch) * outputs;
  ABSL_RAW_CHECK(q.size() == n && grad.size() == n &&
                     actions.size() == static_cast<size_t>(batch) &&
                     targets.size() == static_cast<size_t>(batch),
                 "SelectedActionMse: span sizes do not match batch, outputs");
  std::fill(grad.begin(), grad.end(), 0.0f);
  const float scale = 2.0f / batch;
  double sum = 0.0;
  for (int b = 0; b < batch; ++b) {
    const int a = actions[b];
    ABSL_RAW_CHECK(a >= 0 && a < outputs, "SelectedActionMse: bad action");
    const size_t i = static_cast<size_t>(b) * outputs + a;
    const float diff = q[i] - targets[b];
    sum += static_cast<double>(diff) * diff;
    grad[i] = scale * diff;
  }
  return static_cast<float>(sum / batch);
}

}  // namespace scoe::nn
