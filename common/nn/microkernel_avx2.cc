// AVX2 + FMA micro-kernel (see microkernel.h). Sixteen ymm registers hold a
// 16 x 6 sub-tile (12 accumulators), so the 32 x 12 tile is done as up to
// four sub-tiles, each over the whole kc; per output element the chain of
// FMAs is the same as in every other kernel.
// Compiled with -mavx2 -mfma; called only when the CPU has both.
#include <immintrin.h>

#include "common/nn/microkernel.h"

namespace scoe::nn::internal {
namespace {

static_assert(kMr == 32 && kNr == 12, "sub-tiles of 16 rows x 6 columns");

// Rows [0, 16) of the panel at `a` (stride kMr), columns [0, kCols) of B.
template <int kCols>
void SubTile(int kc, const float* a, long a_cs, const float* b, long b_rs,
             long b_cs, float* c, long ldc, bool accumulate, const float* bias,
             bool relu) {
  __m256 lo[kCols], hi[kCols];
#pragma GCC unroll 6
  for (int j = 0; j < kCols; ++j) {
    if (accumulate) {
      lo[j] = _mm256_loadu_ps(c + j * ldc);
      hi[j] = _mm256_loadu_ps(c + j * ldc + 8);
    } else {
      lo[j] = _mm256_setzero_ps();
      hi[j] = _mm256_setzero_ps();
    }
  }
  const float* col[kCols];
#pragma GCC unroll 6
  for (int j = 0; j < kCols; ++j) col[j] = b + j * b_cs;
  for (long p = 0, off = 0; p < kc; ++p, off += b_rs) {
    const __m256 a0 = _mm256_loadu_ps(a + p * a_cs);
    const __m256 a1 = _mm256_loadu_ps(a + p * a_cs + 8);
#pragma GCC unroll 6
    for (int j = 0; j < kCols; ++j) {
      const __m256 bj = _mm256_broadcast_ss(col[j] + off);
      lo[j] = _mm256_fmadd_ps(a0, bj, lo[j]);
      hi[j] = _mm256_fmadd_ps(a1, bj, hi[j]);
    }
  }
  const __m256 zero = _mm256_setzero_ps();
  __m256 b0 = zero, b1 = zero;
  if (bias != nullptr) {
    b0 = _mm256_loadu_ps(bias);
    b1 = _mm256_loadu_ps(bias + 8);
  }
#pragma GCC unroll 6
  for (int j = 0; j < kCols; ++j) {
    __m256 x0 = lo[j], x1 = hi[j];
    if (bias != nullptr) {
      x0 = _mm256_add_ps(x0, b0);
      x1 = _mm256_add_ps(x1, b1);
    }
    if (relu) {
      x0 = _mm256_max_ps(x0, zero);
      x1 = _mm256_max_ps(x1, zero);
    }
    _mm256_storeu_ps(c + j * ldc, x0);
    _mm256_storeu_ps(c + j * ldc + 8, x1);
  }
}

void SubTileN(int cols, int kc, const float* a, long a_cs, const float* b,
              long b_rs, long b_cs, float* c, long ldc, bool accumulate,
              const float* bias, bool relu) {
  using Fn = decltype(&SubTile<1>);
  static constexpr Fn kByColumns[] = {SubTile<1>, SubTile<2>, SubTile<3>,
                                      SubTile<4>, SubTile<5>, SubTile<6>};
  kByColumns[cols - 1](kc, a, a_cs, b, b_rs, b_cs, c, ldc, accumulate, bias,
                       relu);
}

}  // namespace

void MicroKernelAvx2(SCOE_MICROKERNEL_ARGS) {
  for (int j0 = 0; j0 < ncols; j0 += 6) {
    const int cols = ncols - j0 < 6 ? ncols - j0 : 6;
    for (int i0 = 0; i0 < kMr; i0 += 16) {
      SubTileN(cols, kc, a + i0, a_cs, b + j0 * b_cs, b_rs, b_cs,
               c + j0 * ldc + i0, ldc, accumulate,
               bias != nullptr ? bias + i0 : nullptr, relu);
    }
  }
}

}  // namespace scoe::nn::internal
