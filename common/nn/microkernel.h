// The GEMM micro-kernels behind gemm.cc, one per instruction set, each in its
// own translation unit compiled with that set's flags (see CMakeLists.txt).
// Internal to common/nn. Every kernel computes, for each output element of a
// kMr x ncols tile, the same chain of fused multiply-adds in the same order:
//   acc = accumulate ? c : +0;  for p in 0..kc-1: acc = fma(a[p][i], b[p][j],
//   acc) then, if `bias`, acc = acc + bias[i]; then, if `relu`, acc = acc > 0 ?
//   acc : 0.
// Vectors run across the kMr rows (independent outputs), never across p, so
// the vector width cannot change a single bit. The kernels include nothing
// but <immintrin.h>/<cmath> so no inline function compiled with wider
// instructions can leak into the rest of the program through the linker.
#ifndef SCOE_COMMON_NN_MICROKERNEL_H_
#define SCOE_COMMON_NN_MICROKERNEL_H_

namespace scoe::nn::internal {

// Tile rows (vectorised) and columns of one micro-kernel call; the same for
// every instruction set. A(i, p) = a[i + p * a_cs] for kMr consecutive rows
// (a packed panel, a_cs = kMr, or a column-major matrix read in place);
// B(p, j) = b[p * b_rs + j * b_cs], read in place, so that neither im2col
// nor any other operand is copied a second time.
constexpr int kMr = 32;
constexpr int kNr = 12;

// c: the tile, column-major with leading dimension ldc, all kMr rows
// written; ncols in [1, kNr] columns. bias: kMr floats or null.
#define SCOE_MICROKERNEL_ARGS                                              \
  int kc, const float *a, long a_cs, const float *b, long b_rs, long b_cs, \
      float *c, long ldc, int ncols, bool accumulate, const float *bias,   \
      bool relu
using MicroKernelFn = void (*)(SCOE_MICROKERNEL_ARGS);

void MicroKernelGeneric(SCOE_MICROKERNEL_ARGS);
void MicroKernelAvx2(SCOE_MICROKERNEL_ARGS);
void MicroKernelAvx512(SCOE_MICROKERNEL_ARGS);

}  // namespace scoe::nn::internal

#endif  // SCOE_COMMON_NN_MICROKERNEL_H_
