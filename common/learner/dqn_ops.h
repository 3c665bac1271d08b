// The DQN learner's small numeric pieces, each testable on its own against a
// hand computation: the TD loss (squared or Huber, optionally weighted), the
// dueling head's aggregation and its adjoint, gradient-norm clipping, Polyak
// averaging, the n-step return, the Munchausen-DQN target and QR-DQN's
// quantile targets and quantile Huber loss. Fixed summation orders
// throughout, so the results do not depend on the machine.
#ifndef SCOE_COMMON_LEARNER_DQN_OPS_H_
#define SCOE_COMMON_LEARNER_DQN_OPS_H_

#include "absl/types/span.h"

namespace scoe {

// loss = mean_b w_b * l(q[b][a_b] - target_b), l(d) = d^2 when
// huber_delta == 0, else Huber: d^2 / 2 for |d| <= delta, delta (|d| -
// delta / 2) beyond. `weights` empty means all ones. Writes grad =
// d(loss)/d(q) (zero except at the chosen actions) and, if not empty,
// abs_td[b] = |q[b][a_b] - target_b|. Returns the loss.
float TdLoss(absl::Span<const float> q, int batch, int outputs,
             absl::Span<const int> actions, absl::Span<const float> targets,
             absl::Span<const float> weights, float huber_delta,
             absl::Span<float> grad, absl::Span<float> abs_td);

// Dueling aggregation per sample: raw = [A_0 .. A_{n-1}, V] (n + 1 values),
// q_a = V + (A_a - mean(A)).
void DuelingQ(absl::Span<const float> raw, int batch, int actions,
              absl::Span<float> q);
// Its adjoint: from d(loss)/dq (batch x n) to d(loss)/d(raw) (batch x n+1):
// dA_k = dq_k - sum_a dq_a / n, dV = sum_a dq_a.
void DuelingBackward(absl::Span<const float> dq, int batch, int actions,
                     absl::Span<float> draw);

// The L2 norm of `v`, summed in index order in double.
double L2Norm(absl::Span<const float> v);
// out = v * (max_norm / |v|) if |v| > max_norm, else out = v. Returns |v|.
double ClipByNorm(absl::Span<const float> v, double max_norm,
                  absl::Span<float> out);

// target = tau * online + (1 - tau) * target, elementwise.
void PolyakUpdate(absl::Span<const float> online, float tau,
                  absl::Span<float> target);

// sum_k gamma^k rewards[k], accumulated in double from the last reward back.
double DiscountedSum(absl::Span<const float> rewards, double gamma);

// tau * ln softmax(q / tau)[a] over the `n` values of q, computed stably in
// double as q_a - max q - tau * ln sum_b exp((q_b - max q) / tau). tau > 0.
double ScaledLogPolicy(const float* q, int n, int a, double tau);
// tau * ln sum_b exp(q_b / tau), which equals the entropy-regularised value
// sum_b pi_b (q_b - tau ln pi_b) of pi = softmax(q / tau); in double. As tau
// goes to 0 it tends to max q.
double SoftValue(const float* q, int n, double tau);

// Munchausen-DQN targets (Vieillard et al. 2020; DqnConfig.munchausen) per
// sample b, from the target network's Q-values of the current states
// (`q_cur`) and of the next states (`q_next`), each batch x outputs:
//   targets[b] = rewards[b]
//              + alpha * clip(ScaledLogPolicy(q_cur[b], a_b), clip_min, 0)
//              + bootstrap[b] * SoftValue(q_next[b]),
// bootstrap[b] being g^k, or 0 after success. Summed in double in that
// order, then rounded to float. `targets` may be `rewards` itself.
void MunchausenTargets(absl::Span<const float> q_cur,
                       absl::Span<const float> q_next, int batch, int outputs,
                       absl::Span<const int> actions,
                       absl::Span<const float> rewards,
                       absl::Span<const float> bootstrap, double alpha,
                       double tau, double clip_min, absl::Span<float> targets);

// QR-DQN (Dabney et al. 2018; DqnConfig.quantiles). Quantile values are
// laid out [row][quantile i][action a], i = 0..quantiles-1 for the
// midpoints tau_i = (2i + 1) / (2 * quantiles).
double QuantileMidpoint(int i, int quantiles);

// means[r][a] = sum_i theta[r][i][a] / quantiles, summed in i order in
// double, then rounded to float: each action's Q-value.
void QuantileMeans(absl::Span<const float> theta, int rows, int quantiles,
                   int actions, absl::Span<float> means);

// The target quantiles per sample b (batch x quantiles):
//   targets[b][j] = rewards[b] + bootstrap[b] * q_next[b][j][next_actions[b]]
// in float, or rewards[b] alone when bootstrap[b] is 0 (after success).
// q_next is batch x quantiles x actions.
void QuantileTargets(absl::Span<const float> q_next, int batch, int quantiles,
                     int actions, absl::Span<const int> next_actions,
                     absl::Span<const float> rewards,
                     absl::Span<const float> bootstrap,
                     absl::Span<float> targets);

// The quantile Huber loss of the chosen actions' quantiles theta[b][i][a_b]
// (theta batch x quantiles x actions) against targets[b][j] (batch x
// quantiles), with u_ij = targets[b][j] - theta[b][i][a_b]:
//   l_b = sum_i (1/N) sum_j |tau_i - 1{u_ij < 0}| L(u_ij),
//   L(u) = u^2 / 2 for |u| <= kappa, kappa (|u| - kappa / 2) beyond, and
//   L(u) = |u| when kappa is 0 (the plain quantile loss);
//   loss = mean_b w_b l_b, `weights` empty meaning all ones.
// Writes grad = d(loss)/d(theta) (zero except at the chosen actions) and,
// if not empty, sample_loss[b] = l_b. Sums in double in b, i, j order.
// Returns the loss.
float QuantileHuberLoss(absl::Span<const float> theta, int batch, int quantiles,
                        int actions, absl::Span<const int> chosen,
                        absl::Span<const float> targets,
                        absl::Span<const float> weights, float kappa,
                        absl::Span<float> grad, absl::Span<float> sample_loss);

}  // namespace scoe

#endif  // SCOE_COMMON_LEARNER_DQN_OPS_H_
