// Single-threaded float matrix products on raw column-major buffers, on this
// project's own register-blocked kernels (microkernel.h), with packing
// buffers owned by the caller so that a product in steady state never calls
// malloc. The summation order is part of the contract: every output element
// is one chain of fused multiply-adds over k in increasing order, starting
// from +0 (or from C when accumulating), then + bias, then ReLU. So a result
// does not depend on the instruction set (AVX-512, AVX2, plain C++), the
// blocking, the batch size or which other columns are in the product.
// Not thread-safe: one GemmWorkspace per thread (each Network owns one).
#ifndef SCOE_COMMON_NN_GEMM_H_
#define SCOE_COMMON_NN_GEMM_H_

#include <cstddef>
#include <vector>

namespace scoe::nn {

// Storage order of an operand as seen by the product: kTransposed reads a
// column-major buffer of the transposed shape, i.e. op(A) = A^T.
enum class Op { kNormal, kTransposed };

class GemmWorkspace {
 public:
  GemmWorkspace() = default;
  // Copies start empty: packing buffers hold no state worth copying.
  GemmWorkspace(const GemmWorkspace&) {}
  GemmWorkspace& operator=(const GemmWorkspace&) { return *this; }

  // C (m x n, leading dimension ldc) = op(A) (m x k) * op(B) (k x n), or
  // C += ... when `accumulate`. A is m x k with leading dimension lda when
  // op_a is kNormal, else a k x m buffer; likewise B. Then, if `row_bias`
  // (m floats) is given, C(i, j) += row_bias[i]; then, if `relu`,
  // C = max(C, 0). Runs on the kernel path of ActiveKernelPath().
  void Gemm(Op op_a, Op op_b, int m, int n, int k, const float* a, int lda,
            const float* b, int ldb, float* c, int ldc, bool accumulate,
            const float* row_bias = nullptr, bool relu = false);

 private:
  float* Buffer(std::vector<float>& buffer, std::size_t size);

  std::vector<float> block_a_;
};

// sums[i] = sum over j in increasing order of x(i, j), x m x n column-major
// with leading dimension ldx: the bias gradient, in a fixed order.
void RowSums(const float* x, int m, int n, int ldx, float* sums);

}  // namespace scoe::nn

#endif  // SCOE_COMMON_NN_GEMM_H_
