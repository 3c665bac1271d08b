// The DQN loss: squared TD error on the action taken, averaged over the batch.
#ifndef SCOE_COMMON_NN_LOSS_H_
#define SCOE_COMMON_NN_LOSS_H_

#include "absl/types/span.h"

namespace scoe::nn {

// loss = mean_b (q[b][a_b] - target_b)^2 with q batch x outputs row-major.
// Writes grad = d(loss)/d(q) (batch x outputs, zero except at the chosen
// actions) and returns the loss. Actions must lie in [0, outputs) (checked).
float SelectedActionMse(absl::Span<const float> q, int batch, int outputs,
                        absl::Span<const int> actions,
                        absl::Span<const float> targets,
                        absl::Span<float> grad);

}  // namespace scoe::nn

#endif  // SCOE_COMMON_NN_LOSS_H_
