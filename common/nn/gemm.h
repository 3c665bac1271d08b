// Single-threaded float matrix products on raw column-major buffers, done by
// Eigen's own GEMM kernel (gebp) with packing buffers owned by the caller, so
// a product in steady state never calls malloc. Eigen's `C.noalias() = A * B`
// would allocate its packing buffers on each call once they pass 128 KiB.
// Not thread-safe: one GemmWorkspace per thread (each Network owns one).
#ifndef SCOE_COMMON_NN_GEMM_H_
#define SCOE_COMMON_NN_GEMM_H_

#include <Eigen/Core>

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
  // op_a is kNormal, else a k x m buffer; likewise B.
  void Gemm(Op op_a, Op op_b, int m, int n, int k, const float* a, int lda,
            const float* b, int ldb, float* c, int ldc, bool accumulate);

 private:
  float* Buffer(Eigen::VectorXf& buffer, Eigen::Index size);

  Eigen::VectorXf block_a_;
  Eigen::VectorXf block_b_;
};

}  // namespace scoe::nn

#endif  // SCOE_COMMON_NN_GEMM_H_
