// AVX-512 micro-kernel (see microkernel.h): a 32 x ncols tile held in
// 2 x ncols zmm accumulators (24 of the 32 registers at ncols = 12).
// Compiled with -mavx512f -mfma; called only when the CPU has AVX-512F.
#include <immintrin.h>

#include "common/nn/microkernel.h"

namespace scoe::nn::internal {
namespace {

static_assert(kMr == 32, "two zmm vectors per column");

template <int kCols>
void Tile(int kc, const float* a, long a_cs, const float* b, long b_rs,
          long b_cs, float* c, long ldc, bool accumulate, const float* bias,
          bool relu) {
  __m512 lo[kCols], hi[kCols];
#pragma GCC unroll 12
  for (int j = 0; j < kCols; ++j) {
    if (accumulate) {
      lo[j] = _mm512_loadu_ps(c + j * ldc);
      hi[j] = _mm512_loadu_ps(c + j * ldc + 16);
    } else {
      lo[j] = _mm512_setzero_ps();
      hi[j] = _mm512_setzero_ps();
    }
  }
  const float* col[kCols];
#pragma GCC unroll 12
  for (int j = 0; j < kCols; ++j) col[j] = b + j * b_cs;
  for (long p = 0, off = 0; p < kc; ++p, off += b_rs) {
    const __m512 a0 = _mm512_loadu_ps(a + p * a_cs);
    const __m512 a1 = _mm512_loadu_ps(a + p * a_cs + 16);
#pragma GCC unroll 12
    for (int j = 0; j < kCols; ++j) {
      const __m512 bj = _mm512_set1_ps(col[j][off]);
      lo[j] = _mm512_fmadd_ps(a0, bj, lo[j]);
      hi[j] = _mm512_fmadd_ps(a1, bj, hi[j]);
    }
  }
  const __m512 zero = _mm512_setzero_ps();
  __m512 b0 = zero, b1 = zero;
  if (bias != nullptr) {
    b0 = _mm512_loadu_ps(bias);
    b1 = _mm512_loadu_ps(bias + 16);
  }
#pragma GCC unroll 12
  for (int j = 0; j < kCols; ++j) {
    __m512 x0 = lo[j], x1 = hi[j];
    if (bias != nullptr) {
      x0 = _mm512_add_ps(x0, b0);
      x1 = _mm512_add_ps(x1, b1);
    }
    if (relu) {
      // max(x, 0) returns the second operand for NaN, as `x > 0 ? x : 0`.
      x0 = _mm512_max_ps(x0, zero);
      x1 = _mm512_max_ps(x1, zero);
    }
    _mm512_storeu_ps(c + j * ldc, x0);
    _mm512_storeu_ps(c + j * ldc + 16, x1);
  }
}

}  // namespace

void MicroKernelAvx512(SCOE_MICROKERNEL_ARGS) {
  using Fn = decltype(&Tile<1>);
  static constexpr Fn kByColumns[] = {Tile<1>, Tile<2>,  Tile<3>,  Tile<4>,
                                      Tile<5>, Tile<6>,  Tile<7>,  Tile<8>,
                                      Tile<9>, Tile<10>, Tile<11>, Tile<12>};
  kByColumns[ncols - 1](kc, a, a_cs, b, b_rs, b_cs, c, ldc, accumulate, bias,
                        relu);
}

}  // namespace scoe::nn::internal
