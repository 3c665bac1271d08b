// See peak_fma.h. Compiled with -mavx2 -mfma.
#include <immintrin.h>

#include "bench/nn/peak_fma.h"

namespace scoe::nn {

float PeakFmaAvx2(long iterations) {
  __m256 a0 = _mm256_set1_ps(0.001f * 0);
  __m256 a1 = _mm256_set1_ps(0.001f * 1);
  __m256 a2 = _mm256_set1_ps(0.001f * 2);
  __m256 a3 = _mm256_set1_ps(0.001f * 3);
  __m256 a4 = _mm256_set1_ps(0.001f * 4);
  __m256 a5 = _mm256_set1_ps(0.001f * 5);
  __m256 a6 = _mm256_set1_ps(0.001f * 6);
  __m256 a7 = _mm256_set1_ps(0.001f * 7);
  __m256 a8 = _mm256_set1_ps(0.001f * 8);
  __m256 a9 = _mm256_set1_ps(0.001f * 9);
  __m256 a10 = _mm256_set1_ps(0.001f * 10);
  __m256 a11 = _mm256_set1_ps(0.001f * 11);
  const __m256 x = _mm256_set1_ps(0.999999f);
  const __m256 y = _mm256_set1_ps(1e-7f);
  // Separate variables, so every accumulator lives in a register.
  for (long it = 0; it < iterations; ++it) {
    a0 = _mm256_fmadd_ps(a0, x, y);
    a1 = _mm256_fmadd_ps(a1, x, y);
    a2 = _mm256_fmadd_ps(a2, x, y);
    a3 = _mm256_fmadd_ps(a3, x, y);
    a4 = _mm256_fmadd_ps(a4, x, y);
    a5 = _mm256_fmadd_ps(a5, x, y);
    a6 = _mm256_fmadd_ps(a6, x, y);
    a7 = _mm256_fmadd_ps(a7, x, y);
    a8 = _mm256_fmadd_ps(a8, x, y);
    a9 = _mm256_fmadd_ps(a9, x, y);
    a10 = _mm256_fmadd_ps(a10, x, y);
    a11 = _mm256_fmadd_ps(a11, x, y);
  }
  __m256 sum = a0;
  sum = _mm256_add_ps(sum, a1);
  sum = _mm256_add_ps(sum, a2);
  sum = _mm256_add_ps(sum, a3);
  sum = _mm256_add_ps(sum, a4);
  sum = _mm256_add_ps(sum, a5);
  sum = _mm256_add_ps(sum, a6);
  sum = _mm256_add_ps(sum, a7);
  sum = _mm256_add_ps(sum, a8);
  sum = _mm256_add_ps(sum, a9);
  sum = _mm256_add_ps(sum, a10);
  sum = _mm256_add_ps(sum, a11);
  float out[8];
  _mm256_storeu_ps(out, sum);
  return out[0] + out[1] + out[2] + out[3] + out[4] + out[5] + out[6] + out[7];
}

}  // namespace scoe::nn
