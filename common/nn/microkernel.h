// The GEMM micro-kernels behind gemm.cc, one per instruction set, each in its
// own translation unit compiled with that set's flags (see CMakeLists.txt).
// Internal to common/nn. Every kernel computes, for each output element of a
// kMr x ncols tile, the same chain of fused multiply-adds in the same order:
//   acc = accumulate ? c : +0;  for p in 0..kc-1: acc = fma(a[p][i], b[p][j], acc)
//   then, if `bias`, acc = acc + bias[i]; then, if `relu`, acc = acc > 0 ? acc : 0.
// Vectors run across the kMr rows (independent outputs), never across p, so
// the vector width cannot change a single bit. The kernels include nothing
// but <immintrin.h>/<cmath> so no inline function compiled with wider
// instructions can leak into the rest of the program through the linker.
#ifndef SCOE_COMMON_NN_MICROKERNEL_H_
#define SCOE_COMMON_NN_MICROKERNEL_H_

namespace scoe::nn::internal {

// Tile rows (vectorised) and columns of one micro-kernel call; the same for
// every instruction set. A packed A panel is kc x kMr floats (row p holds
// A[i0..i0+kMr)[p]), a packed B panel kc x kNr floats.
constexpr int kMr = 32;
constexpr int kNr = 12;

// c: the tile, column-major with leading dimension ldc, all kMr rows
// written; ncols in [1, kNr] columns. bias: kMr floats or null.
using MicroKernelFn = void (*)(int kc, const float* a, const float* b,
                               float* c, long ldc, int ncols, bool accumulate,
                               const float* bias, bool relu);

void MicroKernelGeneric(int kc, const float* a, const float* b, float* c,
                        long ldc, int ncols, bool accumulate,
                        const float* bias, bool relu);
void MicroKernelAvx2(int kc, const float* a, const float* b, float* c,
                     long ldc, int ncols, bool accumulate, const float* bias,
                     bool relu);
void MicroKernelAvx512(int kc, const float* a, const float* b, float* c,
                       long ldc, int ncols, bool accumulate, const float* bias,
                       bool relu);

}  // namespace scoe::nn::internal

#endif  // SCOE_COMMON_NN_MICROKERNEL_H_
