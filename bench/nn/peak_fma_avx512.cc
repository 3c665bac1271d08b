// See peak_fma.h. Compiled with -mavx512f -mfma; includes nothing else, so
// no AVX-512 code leaks into the rest of the benchmark.
#include <immintrin.h>

#include "bench/nn/peak_fma.h"

namespace scoe::nn {

float PeakFmaAvx512(long iterations) {
  // 24 accumulators, as many as the GEMM micro-kernel keeps.
  __m512 a0 = _mm512_set1_ps(0.001f * 0);
  __m512 a1 = _mm512_set1_ps(0.001f * 1);
  __m512 a2 = _mm512_set1_ps(0.001f * 2);
  __m512 a3 = _mm512_set1_ps(0.001f * 3);
  __m512 a4 = _mm512_set1_ps(0.001f * 4);
  __m512 a5 = _mm512_set1_ps(0.001f * 5);
  __m512 a6 = _mm512_set1_ps(0.001f * 6);
  __m512 a7 = _mm512_set1_ps(0.001f * 7);
  __m512 a8 = _mm512_set1_ps(0.001f * 8);
  __m512 a9 = _mm512_set1_ps(0.001f * 9);
  __m512 a10 = _mm512_set1_ps(0.001f * 10);
  __m512 a11 = _mm512_set1_ps(0.001f * 11);
  __m512 a12 = _mm512_set1_ps(0.001f * 12);
  __m512 a13 = _mm512_set1_ps(0.001f * 13);
  __m512 a14 = _mm512_set1_ps(0.001f * 14);
  __m512 a15 = _mm512_set1_ps(0.001f * 15);
  __m512 a16 = _mm512_set1_ps(0.001f * 16);
  __m512 a17 = _mm512_set1_ps(0.001f * 17);
  __m512 a18 = _mm512_set1_ps(0.001f * 18);
  __m512 a19 = _mm512_set1_ps(0.001f * 19);
  __m512 a20 = _mm512_set1_ps(0.001f * 20);
  __m512 a21 = _mm512_set1_ps(0.001f * 21);
  __m512 a22 = _mm512_set1_ps(0.001f * 22);
  __m512 a23 = _mm512_set1_ps(0.001f * 23);
  const __m512 x = _mm512_set1_ps(0.999999f);
  const __m512 y = _mm512_set1_ps(1e-7f);
  // Separate variables, so every accumulator lives in a register.
  for (long it = 0; it < iterations; ++it) {
    a0 = _mm512_fmadd_ps(a0, x, y);
    a1 = _mm512_fmadd_ps(a1, x, y);
    a2 = _mm512_fmadd_ps(a2, x, y);
    a3 = _mm512_fmadd_ps(a3, x, y);
    a4 = _mm512_fmadd_ps(a4, x, y);
    a5 = _mm512_fmadd_ps(a5, x, y);
    a6 = _mm512_fmadd_ps(a6, x, y);
    a7 = _mm512_fmadd_ps(a7, x, y);
    a8 = _mm512_fmadd_ps(a8, x, y);
    a9 = _mm512_fmadd_ps(a9, x, y);
    a10 = _mm512_fmadd_ps(a10, x, y);
    a11 = _mm512_fmadd_ps(a11, x, y);
    a12 = _mm512_fmadd_ps(a12, x, y);
    a13 = _mm512_fmadd_ps(a13, x, y);
    a14 = _mm512_fmadd_ps(a14, x, y);
    a15 = _mm512_fmadd_ps(a15, x, y);
    a16 = _mm512_fmadd_ps(a16, x, y);
    a17 = _mm512_fmadd_ps(a17, x, y);
    a18 = _mm512_fmadd_ps(a18, x, y);
    a19 = _mm512_fmadd_ps(a19, x, y);
    a20 = _mm512_fmadd_ps(a20, x, y);
    a21 = _mm512_fmadd_ps(a21, x, y);
    a22 = _mm512_fmadd_ps(a22, x, y);
    a23 = _mm512_fmadd_ps(a23, x, y);
  }
  __m512 sum = a0;
  sum = _mm512_add_ps(sum, a1);
  sum = _mm512_add_ps(sum, a2);
  sum = _mm512_add_ps(sum, a3);
  sum = _mm512_add_ps(sum, a4);
  sum = _mm512_add_ps(sum, a5);
  sum = _mm512_add_ps(sum, a6);
  sum = _mm512_add_ps(sum, a7);
  sum = _mm512_add_ps(sum, a8);
  sum = _mm512_add_ps(sum, a9);
  sum = _mm512_add_ps(sum, a10);
  sum = _mm512_add_ps(sum, a11);
  sum = _mm512_add_ps(sum, a12);
  sum = _mm512_add_ps(sum, a13);
  sum = _mm512_add_ps(sum, a14);
  sum = _mm512_add_ps(sum, a15);
  sum = _mm512_add_ps(sum, a16);
  sum = _mm512_add_ps(sum, a17);
  sum = _mm512_add_ps(sum, a18);
  sum = _mm512_add_ps(sum, a19);
  sum = _mm512_add_ps(sum, a20);
  sum = _mm512_add_ps(sum, a21);
  sum = _mm512_add_ps(sum, a22);
  sum = _mm512_add_ps(sum, a23);
  return _mm512_reduce_add_ps(sum);
}

}  // namespace scoe::nn
