#include "common/learner/dqn_ops.h"

#include <algorithm>
#include <cmath>

#include "absl/base/internal/raw_logging.h"

namespace scoe {

float TdLoss(absl::Span<const float> q, int batch, int outputs,
             absl::Span<const int> actions, absl::Span<const float> targets,
             absl::Span<const float> weights, float huber_delta,
             absl::Span<float> grad, absl::Span<float> abs_td) {
  ABSL_RAW_CHECK(batch >= 1 && outputs >= 1, "TdLoss: empty batch");
  const size_t n = static_cast<size_t>(batch) * outputs;
  ABSL_RAW_CHECK(
      q.size() == n && grad.size() == n &&
          actions.size() == static_cast<size_t>(batch) &&
          targets.size() == static_cast<size_t>(batch) &&
          (weights.empty() || weights.size() == static_cast<size_t>(batch)) &&
          (abs_td.empty() || abs_td.size() == static_cast<size_t>(batch)),
      "TdLoss: span sizes do not match batch, outputs");
  ABSL_RAW_CHECK(huber_delta >= 0, "TdLoss: negative huber_delta");
  std::fill(grad.begin(), grad.end(), 0.0f);
  const bool huber = huber_delta > 0;
  // d/dd of d^2 is 2d, of the Huber loss d (inside) or +-delta (outside).
  const float scale = (huber ? 1.0f : 2.0f) / batch;
  double sum = 0.0;
  for (int b = 0; b < batch; ++b) {
    const int a = actions[b];
    ABSL_RAW_CHECK(a >= 0 && a < outputs, "TdLoss: bad action");
    const size_t i = static_cast<size_t>(b) * outputs + a;
    const float d = q[i] - targets[b];
    const float w = weights.empty() ? 1.0f : weights[b];
    const float ad = std::fabs(d);
    if (!abs_td.empty()) abs_td[b] = ad;
    float l, g;
    if (!huber) {
      l = d * d;
      g = d;
    } else if (ad <= huber_delta) {
      l = 0.5f * d * d;
      g = d;
    } else {
      l = huber_delta * (ad - 0.5f * huber_delta);
      g = d > 0 ? huber_delta : -huber_delta;
    }
    sum += static_cast<double>(w) * l;
    grad[i] = scale * w * g;
  }
  return static_cast<float>(sum / batch);
}

void DuelingQ(absl::Span<const float> raw, int batch, int actions,
              absl::Span<float> q) {
  const int in = actions + 1;
  ABSL_RAW_CHECK(raw.size() == static_cast<size_t>(batch) * in &&
                     q.size() == static_cast<size_t>(batch) * actions,
                 "DuelingQ: span sizes");
  for (int b = 0; b < batch; ++b) {
    const float* r = raw.data() + static_cast<size_t>(b) * in;
    float sum = 0;
    for (int a = 0; a < actions; ++a) sum += r[a];
    const float mean = sum / actions;
    const float v = r[actions];
    float* out = q.data() + static_cast<size_t>(b) * actions;
    for (int a = 0; a < actions; ++a) out[a] = v + (r[a] - mean);
  }
}

void DuelingBackward(absl::Span<const float> dq, int batch, int actions,
                     absl::Span<float> draw) {
  const int in = actions + 1;
  ABSL_RAW_CHECK(draw.size() == static_cast<size_t>(batch) * in &&
                     dq.size() == static_cast<size_t>(batch) * actions,
                 "DuelingBackward: span sizes");
  for (int b = 0; b < batch; ++b) {
    const float* g = dq.data() + static_cast<size_t>(b) * actions;
    float sum = 0;
    for (int a = 0; a < actions; ++a) sum += g[a];
    const float mean = sum / actions;
    float* out = draw.data() + static_cast<size_t>(b) * in;
    for (int a = 0; a < actions; ++a) out[a] = g[a] - mean;
    out[actions] = sum;
  }
}

double L2Norm(absl::Span<const float> v) {
  double s = 0;
  for (float x : v) s += static_cast<double>(x) * x;
  return std::sqrt(s);
}

double ClipByNorm(absl::Span<const float> v, double max_norm,
                  absl::Span<float> out) {
  ABSL_RAW_CHECK(v.size() == out.size(), "ClipByNorm: span sizes");
  const double norm = L2Norm(v);
  if (norm > max_norm) {
    const float f = static_cast<float>(max_norm / norm);
    for (size_t i = 0; i < v.size(); ++i) out[i] = v[i] * f;
  } else {
    std::copy(v.begin(), v.end(), out.begin());
  }
  return norm;
}

void PolyakUpdate(absl::Span<const float> online, float tau,
                  absl::Span<float> target) {
  ABSL_RAW_CHECK(online.size() == target.size(), "PolyakUpdate: span sizes");
  const float keep = 1.0f - tau;
  for (size_t i = 0; i < online.size(); ++i) {
    target[i] = tau * online[i] + keep * target[i];
  }
}

double DiscountedSum(absl::Span<const float> rewards, double gamma) {
  double g = 0;
  for (size_t k = rewards.size(); k-- > 0;) g = rewards[k] + gamma * g;
  return g;
}

namespace {

// max q and sum_b exp((q_b - max q) / tau), in index order.
void ShiftedSum(const float* q, int n, double tau, double* max_q, double* sum) {
  double m = q[0];
  for (int b = 1; b < n; ++b) m = std::max(m, static_cast<double>(q[b]));
  double total = 0;
  for (int b = 0; b < n; ++b) total += std::exp((q[b] - m) / tau);
  *max_q = m;
  *sum = total;
}

}  // namespace

double ScaledLogPolicy(const float* q, int n, int a, double tau) {
  double m, sum;
  ShiftedSum(q, n, tau, &m, &sum);
  return (q[a] - m) - tau * std::log(sum);
}

double SoftValue(const float* q, int n, double tau) {
  double m, sum;
  ShiftedSum(q, n, tau, &m, &sum);
  return m + tau * std::log(sum);
}

void MunchausenTargets(absl::Span<const float> q_cur,
                       absl::Span<const float> q_next, int batch, int outputs,
                       absl::Span<const int> actions,
                       absl::Span<const float> rewards,
                       absl::Span<const float> bootstrap, double alpha,
                       double tau, double clip_min, absl::Span<float> targets) {
  ABSL_RAW_CHECK(q_cur.size() >= static_cast<size_t>(batch) * outputs &&
                     q_next.size() >= static_cast<size_t>(batch) * outputs &&
                     actions.size() >= static_cast<size_t>(batch) &&
                     rewards.size() >= static_cast<size_t>(batch) &&
                     bootstrap.size() >= static_cast<size_t>(batch) &&
                     targets.size() >= static_cast<size_t>(batch),
                 "MunchausenTargets: span too small");
  for (int b = 0; b < batch; ++b) {
    const size_t row = static_cast<size_t>(b) * outputs;
    const double log_pi =
        ScaledLogPolicy(q_cur.data() + row, outputs, actions[b], tau);
    const double bonus = alpha * std::clamp(log_pi, clip_min, 0.0);
    double y = static_cast<double>(rewards[b]) + bonus;
    if (bootstrap[b] != 0) {
      y += static_cast<double>(bootstrap[b]) *
           SoftValue(q_next.data() + row, outputs, tau);
    }
    targets[b] = static_cast<float>(y);
  }
}

double QuantileMidpoint(int i, int quantiles) {
  return (2.0 * i + 1.0) / (2.0 * quantiles);
}

void QuantileMeans(absl::Span<const float> theta, int rows, int quantiles,
                   int actions, absl::Span<float> means) {
  const size_t per_row = static_cast<size_t>(quantiles) * actions;
  ABSL_RAW_CHECK(theta.size() >= static_cast<size_t>(rows) * per_row &&
                     means.size() >= static_cast<size_t>(rows) * actions,
                 "QuantileMeans: span too small");
  for (int r = 0; r < rows; ++r) {
    const float* t = theta.data() + r * per_row;
    for (int a = 0; a < actions; ++a) {
      double sum = 0;
      for (int i = 0; i < quantiles; ++i) sum += t[i * actions + a];
      means[static_cast<size_t>(r) * actions + a] =
          static_cast<float>(sum / quantiles);
    }
  }
}

void QuantileTargets(absl::Span<const float> q_next, int batch, int quantiles,
                     int actions, absl::Span<const int> next_actions,
                     absl::Span<const float> rewards,
                     absl::Span<const float> bootstrap,
                     absl::Span<float> targets) {
  const size_t per_row = static_cast<size_t>(quantiles) * actions;
  ABSL_RAW_CHECK(q_next.size() >= static_cast<size_t>(batch) * per_row &&
                     next_actions.size() >= static_cast<size_t>(batch) &&
                     rewards.size() >= static_cast<size_t>(batch) &&
                     bootstrap.size() >= static_cast<size_t>(batch) &&
                     targets.size() >= static_cast<size_t>(batch) * quantiles,
                 "QuantileTargets: span too small");
  for (int b = 0; b < batch; ++b) {
    const int a = next_actions[b];
    ABSL_RAW_CHECK(a >= 0 && a < actions, "QuantileTargets: bad action");
    const float* q = q_next.data() + b * per_row;
    float* y = targets.data() + static_cast<size_t>(b) * quantiles;
    for (int j = 0; j < quantiles; ++j) {
      y[j] = bootstrap[b] == 0 ? rewards[b]
                               : rewards[b] + bootstrap[b] * q[j * actions + a];
    }
  }
}

float QuantileHuberLoss(absl::Span<const float> theta, int batch, int quantiles,
                        int actions, absl::Span<const int> chosen,
                        absl::Span<const float> targets,
                        absl::Span<const float> weights, float kappa,
                        absl::Span<float> grad, absl::Span<float> sample_loss) {
  ABSL_RAW_CHECK(batch >= 1 && quantiles >= 1 && actions >= 1,
                 "QuantileHuberLoss: empty batch");
  const size_t per_row = static_cast<size_t>(quantiles) * actions;
  const size_t n = static_cast<size_t>(batch) * per_row;
  ABSL_RAW_CHECK(
      theta.size() == n && grad.size() == n &&
          chosen.size() == static_cast<size_t>(batch) &&
          targets.size() == static_cast<size_t>(batch) * quantiles &&
          (weights.empty() || weights.size() == static_cast<size_t>(batch)) &&
          (sample_loss.empty() ||
           sample_loss.size() == static_cast<size_t>(batch)),
      "QuantileHuberLoss: span sizes do not match batch, quantiles, actions");
  ABSL_RAW_CHECK(kappa >= 0, "QuantileHuberLoss: negative kappa");
  std::fill(grad.begin(), grad.end(), 0.0f);
  const double k = kappa;
  double total = 0;
  for (int b = 0; b < batch; ++b) {
    const int a = chosen[b];
    ABSL_RAW_CHECK(a >= 0 && a < actions, "QuantileHuberLoss: bad action");
    const float* y = targets.data() + static_cast<size_t>(b) * quantiles;
    const double w = weights.empty() ? 1.0 : weights[b];
    double l_b = 0;
    for (int i = 0; i < quantiles; ++i) {
      const size_t at = b * per_row + static_cast<size_t>(i) * actions + a;
      const double tau = QuantileMidpoint(i, quantiles);
      double l_i = 0, dl_du = 0;  // sums over j
      for (int j = 0; j < quantiles; ++j) {
        const double u = static_cast<double>(y[j]) - theta[at];
        const double au = std::fabs(u);
        const double asym = u < 0 ? 1.0 - tau : tau;  // |tau - 1{u < 0}|
        double l, g;                                  // L(u), L'(u)
        if (k == 0) {
          l = au;
          g = u > 0 ? 1.0 : (u < 0 ? -1.0 : 0.0);
        } else if (au <= k) {
          l = 0.5 * u * u;
          g = u;
        } else {
          l = k * (au - 0.5 * k);
          g = u > 0 ? k : -k;
        }
        l_i += asym * l;
        dl_du += asym * g;
      }
      l_b += l_i / quantiles;
      // u = y - theta: d/dtheta = -d/du.
      grad[at] = static_cast<float>(-w * dl_du / quantiles / batch);
    }
    if (!sample_loss.empty()) sample_loss[b] = static_cast<float>(l_b);
    total += w * l_b;
  }
  return static_cast<float>(total / batch);
}

}  // namespace scoe
