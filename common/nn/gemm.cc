// See gemm.h. This is the one file that reaches into Eigen's internal GEMM
// API (general_matrix_matrix_product, level3_blocking), pinned to Eigen 3.4.
#include "common/nn/gemm.h"

#include <Eigen/Dense>

#include "absl/base/internal/raw_logging.h"

namespace scoe::nn {
namespace {

using Eigen::Index;

// Products with at most this many columns go through GEMV.
constexpr int kMaxGemvColumns = 3;

// Blocking whose packing buffers are supplied from outside, so the kernel
// uses them instead of alloca/malloc.
class ExternalBlocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  ExternalBlocking(Index mc, Index nc, Index kc, float* block_a,
                   float* block_b) {
    this->m_mc = mc;
    this->m_nc = nc;
    this->m_kc = kc;
    this->m_blockA = block_a;
    this->m_blockB = block_b;
  }
};

template <int kLhsOrder, int kRhsOrder>
void RunGemm(Index m, Index n, Index k, const float* a, Index lda,
             const float* b, Index ldb, float* c, Index ldc,
             Eigen::internal::level3_blocking<float, float>& blocking) {
  Eigen::internal::general_matrix_matrix_product<
      Index, float, kLhsOrder, false, float, kRhsOrder, false, Eigen::ColMajor,
      1>::run(m, n, k, a, lda, b, ldb, c, 1, ldc, 1.0f, blocking, nullptr);
}

}  // namespace

float* GemmWorkspace::Buffer(Eigen::VectorXf& buffer, Eigen::Index size) {
  if (buffer.size() < size) buffer.resize(size);
  return buffer.data();
}

void GemmWorkspace::Gemm(Op op_a, Op op_b, int m, int n, int k, const float* a,
                         int lda, const float* b, int ldb, float* c, int ldc,
                         bool accumulate) {
  ABSL_RAW_CHECK(m >= 0 && n >= 0 && k >= 0, "negative GEMM dimension");
  if (m == 0 || n == 0) return;
  Eigen::Map<Eigen::MatrixXf, 0, Eigen::OuterStride<>> out(
      c, m, n, Eigen::OuterStride<>(ldc));
  if (!accumulate) out.setZero();
  if (k == 0) return;

  if (n <= kMaxGemvColumns) {
    // A few matrix-vector products: Eigen's GEMV streams A once per column
    // without packing it, which beats packing all of A for so few columns
    // (measured: 64x576 by 2 columns, 3.7 us against 9.9 us).
    using ColMat = Eigen::Map<const Eigen::MatrixXf, 0, Eigen::OuterStride<>>;
    using RowMat =
        Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic,
                                       Eigen::RowMajor>,
                   0, Eigen::OuterStride<>>;
    const Index b_stride = op_b == Op::kNormal ? 1 : ldb;
    for (int j = 0; j < n; ++j) {
      Eigen::Map<Eigen::VectorXf> y(c + static_cast<Index>(j) * ldc, m);
      const float* bj =
          b + (op_b == Op::kNormal ? static_cast<Index>(j) * ldb : j);
      Eigen::Map<const Eigen::VectorXf, 0, Eigen::InnerStride<>> x(
          bj, k, Eigen::InnerStride<>(b_stride));
      if (op_a == Op::kNormal) {
        y.noalias() += ColMat(a, m, k, Eigen::OuterStride<>(lda)) * x;
      } else {
        y.noalias() += RowMat(a, m, k, Eigen::OuterStride<>(lda)) * x;
      }
    }
    return;
  }

  Index kc = k, mc = m, nc = n;
  Eigen::internal::computeProductBlockingSizes<float, float, 1, Eigen::Index>(
      kc, mc, nc, 1);
  ExternalBlocking blocking(mc, nc, kc, Buffer(block_a_, kc * mc),
                            Buffer(block_b_, kc * nc));
  constexpr int kCol = Eigen::ColMajor;
  constexpr int kRow = Eigen::RowMajor;
  if (op_a == Op::kNormal && op_b == Op::kNormal) {
    RunGemm<kCol, kCol>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
  } else if (op_a == Op::kNormal) {
    RunGemm<kCol, kRow>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
  } else if (op_b == Op::kNormal) {
    RunGemm<kRow, kCol>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
  } else {
    RunGemm<kRow, kRow>(m, n, k, a, lda, b, ldb, c, ldc, blocking);
  }
}

}  // namespace scoe::nn
