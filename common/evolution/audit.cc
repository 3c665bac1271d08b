#include "common/evolution/audit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace scoe {
namespace {

// The weight of each value in the top k of `v` (1 above the cut, r / m for
// the m values at the cut of which r are needed, 0 below).
std::vector<double> TopWeights(absl::Span<const double> v, int k) {
  std::vector<double> w(v.size(), 0.0);
  if (k <= 0 || v.empty()) return w;
  std::vector<double> sorted(v.begin(), v.end());
  std::sort(sorted.begin(), sorted.end(), std::greater<double>());
  const double cut = sorted[std::min<size_t>(k, sorted.size()) - 1];
  int above = 0, at = 0;
  for (double x : v) {
    above += x > cut;
    at += x == cut;
  }
  const double share = static_cast<double>(k - above) / at;
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i] > cut) {
      w[i] = 1;
    } else if (v[i] == cut) {
      w[i] = share;
    }
  }
  return w;
}

}  // namespace

std::vector<double> AverageRanks(absl::Span<const double> v) {
  std::vector<int> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int x, int y) { return v[x] < v[y]; });
  std::vector<double> rank(v.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    // Ranks i+1 .. j+1 share their mean.
    const double mean = (static_cast<double>(i + 1) + (j + 1)) / 2;
    for (size_t t = i; t <= j; ++t) rank[order[t]] = mean;
    i = j + 1;
  }
  return rank;
}

double Spearman(absl::Span<const double> a, absl::Span<const double> b) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (a.size() != b.size() || a.size() < 2) return nan;
  const std::vector<double> ra = AverageRanks(a), rb = AverageRanks(b);
  // Both rank lists have the mean (n + 1) / 2.
  const double mean = (static_cast<double>(a.size()) + 1) / 2;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double da = ra[i] - mean, db = rb[i] - mean;
    sab += da * db;
    saa += da * da;
    sbb += db * db;
  }
  if (saa == 0 || sbb == 0) return nan;
  return sab / std::sqrt(saa * sbb);
}

int TopK(int n, double share) {
  if (n <= 0) return 0;
  const int k = static_cast<int>(std::ceil(share * n - 1e-9));
  return std::clamp(k, 1, n);
}

double TopOverlap(absl::Span<const double> a, absl::Span<const double> b,
                  int k) {
  if (k <= 0 || a.size() != b.size() || a.empty()) return 0;
  k = std::min<int>(k, static_cast<int>(a.size()));
  const std::vector<double> wa = TopWeights(a, k), wb = TopWeights(b, k);
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += wa[i] * wb[i];
  return sum / k;
}

}  // namespace scoe
