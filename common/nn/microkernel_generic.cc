// Plain C++ micro-kernel (see microkernel.h): std::fma, never a separate
// multiply and add, so it agrees bit for bit with the vector kernels whatever
// the compiler vectorises.
#include <cmath>

#include "common/nn/microkernel.h"

namespace scoe::nn::internal {
namespace {

template <int kCols>
void Tile(int kc, const float* a, long a_cs, const float* b, long b_rs,
          long b_cs, float* c, long ldc, bool accumulate, const float* bias,
          bool relu) {
  float acc[kCols][kMr];
  for (int j = 0; j < kCols; ++j) {
    for (int i = 0; i < kMr; ++i)
      acc[j][i] = accumulate ? c[j * ldc + i] : 0.0f;
  }
  for (int p = 0; p < kc; ++p) {
    const float* ap = a + p * a_cs;
    const float* bp = b + p * b_rs;
    for (int j = 0; j < kCols; ++j) {
      const float bj = bp[j * b_cs];
      for (int i = 0; i < kMr; ++i) acc[j][i] = std::fma(ap[i], bj, acc[j][i]);
    }
  }
  for (int j = 0; j < kCols; ++j) {
    for (int i = 0; i < kMr; ++i) {
      float v = acc[j][i];
      if (bias != nullptr) v = v + bias[i];
      if (relu) v = v > 0.0f ? v : 0.0f;
      c[j * ldc + i] = v;
    }
  }
}

}  // namespace

void MicroKernelGeneric(SCOE_MICROKERNEL_ARGS) {
  using Fn = decltype(&Tile<1>);
  static constexpr Fn kByColumns[] = {Tile<1>, Tile<2>,  Tile<3>,  Tile<4>,
                                      Tile<5>, Tile<6>,  Tile<7>,  Tile<8>,
                                      Tile<9>, Tile<10>, Tile<11>, Tile<12>};
  kByColumns[ncols - 1](kc, a, a_cs, b, b_rs, b_cs, c, ldc, accumulate, bias,
                        relu);
}

}  // namespace scoe::nn::internal
