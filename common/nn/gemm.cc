// See gemm.h. A BLIS-style loop nest around the micro-kernels of
// microkernel.h: A is packed in blocks of mc x kc (panels of kMr rows), B is
// read in place (its columns are streams the prefetchers follow; packing it
// would copy the whole im2col matrix once more), and each micro-kernel call
// continues the FMA chains of its tile over one kc block. Blocking only
// decides where a chain is paused (its float stored to C and reloaded,
// which is exact), never the order of its terms, so none of these constants
// can change a bit; they are the same for every instruction set anyway.
#include "common/nn/gemm.h"

#include <algorithm>
#include <cstring>

#include "absl/base/internal/raw_logging.h"
#include "common/nn/microkernel.h"
#include "common/nn/numerics.h"

namespace scoe::nn {
namespace {

using internal::kMr;
using internal::kNr;

// Depth of one block: the kNr columns of B over kc stay in L1 (13.5 KiB at
// 288), an A block (kMc x kc) in L2. k is split into equal blocks of at most
// this depth (576 -> 2 x 288).
constexpr int kMaxKc = 320;
constexpr int kMc = 128;  // multiple of kMr
constexpr int kNc = 384;  // multiple of kNr

internal::MicroKernelFn Kernel(KernelPath path) {
  switch (path) {
    case KernelPath::kAvx512:
      return internal::MicroKernelAvx512;
    case KernelPath::kAvx2:
      return internal::MicroKernelAvx2;
    case KernelPath::kGeneric:
      break;
  }
  return internal::MicroKernelGeneric;
}

// op(A)(ic.., pc..) into panels of kMr rows: panel r, row p at
// dst[r * kc * kMr + p * kMr + i]; rows past mc are zero.
void PackA(Op op, const float* a, long lda, int ic, int mc, int pc, int kc,
           float* dst) {
  for (int r = 0; r < mc; r += kMr) {
    const int rows = std::min(kMr, mc - r);
    float* panel = dst + static_cast<long>(r) * kc;
    if (op == Op::kNormal) {
      for (int p = 0; p < kc; ++p) {
        const float* src = a + (ic + r) + (pc + p) * lda;
        float* d = panel + p * kMr;
        std::memcpy(d, src, sizeof(float) * rows);
        if (rows < kMr) std::memset(d + rows, 0, sizeof(float) * (kMr - rows));
      }
    } else {
      if (rows < kMr) std::memset(panel, 0, sizeof(float) * kMr * kc);
      for (int i = 0; i < rows; ++i) {
        const float* src = a + pc + (ic + r + i) * lda;
        for (int p = 0; p < kc; ++p) panel[p * kMr + i] = src[p];
      }
    }
  }
}

}  // namespace

float* GemmWorkspace::Buffer(std::vector<float>& buffer, size_t size) {
  if (buffer.size() < size) buffer.resize(size);
  return buffer.data();
}

void GemmWorkspace::Gemm(Op op_a, Op op_b, int m, int n, int k, const float* a,
                         int lda, const float* b, int ldb, float* c, int ldc,
                         bool accumulate, const float* row_bias, bool relu) {
  ABSL_RAW_CHECK(m >= 0 && n >= 0 && k >= 0, "negative GEMM dimension");
  if (m == 0 || n == 0) return;
  if (k == 0) {
    for (int j = 0; j < n; ++j) {
      float* cj = c + static_cast<long>(j) * ldc;
      for (int i = 0; i < m; ++i) {
        float v = accumulate ? cj[i] : 0.0f;
        if (row_bias != nullptr) v = v + row_bias[i];
        if (relu) v = v > 0.0f ? v : 0.0f;
        cj[i] = v;
      }
    }
    return;
  }
  const internal::MicroKernelFn kernel = Kernel(ActiveKernelPath());
  const int k_blocks = (k + kMaxKc - 1) / kMaxKc;
  const int kc_max = (k + k_blocks - 1) / k_blocks;
  const int mc_max = std::min(kMc, (m + kMr - 1) / kMr * kMr);
  // A is read in place when its columns hold whole panels of kMr rows (the
  // weights of every conv layer, the output gradient in their backward
  // pass); otherwise packed block by block.
  const bool pack_a = op_a == Op::kTransposed || m % kMr != 0;
  float* packed_a =
      pack_a ? Buffer(block_a_, static_cast<size_t>(mc_max) * kc_max) : nullptr;
  const long a_cs = pack_a ? kMr : lda;
  // B is read in place: B(p, j) = b[p * b_rs + j * b_cs].
  const long b_rs = op_b == Op::kNormal ? 1 : ldb;
  const long b_cs = op_b == Op::kNormal ? ldb : 1;
  float tile[kMr * kNr] = {};
  float tile_bias[kMr];
  for (int jc = 0; jc < n; jc += kNc) {
    const int nc = std::min(kNc, n - jc);
    for (int pc = 0; pc < k; pc += kc_max) {
      const int kc = std::min(kc_max, k - pc);
      const bool acc = accumulate || pc > 0;
      const bool last = pc + kc == k;
      for (int ic = 0; ic < m; ic += kMc) {
        const int mc = std::min(kMc, m - ic);
        if (pack_a) PackA(op_a, a, lda, ic, mc, pc, kc, packed_a);
        for (int jr = 0; jr < nc; jr += kNr) {
          const int cols = std::min(kNr, nc - jr);
          const float* pb = b + pc * b_rs + (jc + jr) * b_cs;
          for (int ir = 0; ir < mc; ir += kMr) {
            const int rows = std::min(kMr, mc - ir);
            const float* pa = pack_a
                                  ? packed_a + static_cast<long>(ir) * kc
                                  : a + (ic + ir) + static_cast<long>(pc) * lda;
            float* ct = c + (ic + ir) + static_cast<long>(jc + jr) * ldc;
            const float* bias =
                last && row_bias != nullptr ? row_bias + ic + ir : nullptr;
            const bool relu_now = last && relu;
            if (rows == kMr) {
              kernel(kc, pa, a_cs, pb, b_rs, b_cs, ct, ldc, cols, acc, bias,
                     relu_now);
              continue;
            }
            // A ragged tile runs in a full-height scratch tile.
            if (acc) {
              for (int j = 0; j < cols; ++j) {
                std::memcpy(tile + j * kMr, ct + static_cast<long>(j) * ldc,
                            sizeof(float) * rows);
              }
            }
            if (bias != nullptr) {
              std::memset(tile_bias, 0, sizeof(tile_bias));
              std::memcpy(tile_bias, bias, sizeof(float) * rows);
              bias = tile_bias;
            }
            kernel(kc, pa, a_cs, pb, b_rs, b_cs, tile, kMr, cols, acc, bias,
                   relu_now);
            for (int j = 0; j < cols; ++j) {
              std::memcpy(ct + static_cast<long>(j) * ldc, tile + j * kMr,
                          sizeof(float) * rows);
            }
          }
        }
      }
    }
  }
}

void RowSums(const float* x, int m, int n, int ldx, float* sums) {
  for (int i = 0; i < m; ++i) sums[i] = 0.0f;
  for (int j = 0; j < n; ++j) {
    const float* xj = x + static_cast<long>(j) * ldx;
    for (int i = 0; i < m; ++i) sums[i] = sums[i] + xj[i];
  }
}

}  // namespace scoe::nn
