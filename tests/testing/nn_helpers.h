// Random inputs and dot products for the network's tests (numeric-gradient
// checks, bit-identity of the kernels). gtest-free.
#ifndef SCOE_TESTS_TESTING_NN_HELPERS_H_
#define SCOE_TESTS_TESTING_NN_HELPERS_H_

#include <cstddef>
#include <vector>

#include "common/base/rng.h"

namespace scoe::testing {

// `n` floats uniform in [lo, hi) from `rng`.
inline std::vector<float> RandomVector(Rng& rng, size_t n, float lo = -1.0f,
                                       float hi = 1.0f) {
  std::vector<float> v(n);
  for (float& x : v) x = lo + (hi - lo) * rng.UniformFloat();
  return v;
}

// sum a[i] * b[i] in double, in index order.
inline double Dot(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) s += double{a[i]} * b[i];
  return s;
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_NN_HELPERS_H_
