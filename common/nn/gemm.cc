#include "common/nn/gemm.h"

#include <cstdint>
#include <stdexcept>

#include <Eigen/Dense>

// Gemm::accumulate calls Eigen internals whose signatures are those of the 3.4 series.
static_assert(EIGEN_VERSION_AT_LEAST(3, 4, 0), "es_nn needs Eigen 3.4");
static_assert(!EIGEN_VERSION_AT_LEAST(3, 4, 90), "Gemm uses Eigen 3.4 internals; check them before upgrading");

namespace es::nn {
namespace {

using Eigen::Index;

// Lends caller-owned packing buffers and precomputed blocking sizes to Eigen's kernel.
class BorrowedBlocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  BorrowedBlocking(Index mc, Index nc, Index kc, float* block_a, float* block_b) {
    m_mc = mc;
    m_nc = nc;
    m_kc = kc;
    m_blockA = block_a;
    m_blockB = block_b;
  }
};

template <int LhsOrder, int RhsOrder>
void packed_product(Index m, Index n, Index k, const float* a, Index lda, const float* b, Index ldb, float* c,
                    Index ldc, BorrowedBlocking& blocking) {
  Eigen::internal::general_matrix_matrix_product<Index, float, LhsOrder, false, float, RhsOrder, false,
                                                 Eigen::ColMajor, 1>::run(m, n, k, a, lda, b, ldb, c, 1, ldc, 1.0f,
                                                                          blocking, nullptr);
}

}  // namespace

Gemm::Gemm(Op op, Index m, Index n, Index k) : op_(op), m_(m), n_(n), k_(k) {
  if (m < 0 || n < 0 || k < 0) throw std::invalid_argument("Gemm: negative dimension");
  // Same dispatch as Eigen's: tiny products go coefficient-wise and vector-shaped ones to GEMV.
  packed_ = m > 0 && n > 0 && k > 0 && m != 1 && n != 1 && m + n + k >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD;
  if (!packed_) return;
  kc_ = k;
  mc_ = m;
  nc_ = n;
  Eigen::internal::computeProductBlockingSizes<float, float, 1>(kc_, mc_, nc_, Index{1});
  lhs_block_ = mc_ * kc_;
  rhs_block_ = kc_ * nc_;
}

void Gemm::accumulate(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b,
                      Eigen::Ref<Matrix> c, float* workspace) const {
  const bool ta = op_ == Op::kTN;
  const bool tb = op_ == Op::kNT;
  if ((ta ? a.cols() : a.rows()) != m_ || (ta ? a.rows() : a.cols()) != k_ ||
      (tb ? b.cols() : b.rows()) != k_ || (tb ? b.rows() : b.cols()) != n_ || c.rows() != m_ || c.cols() != n_) {
    throw std::invalid_argument("Gemm::accumulate: operand shapes differ from the planned product");
  }
  if (!packed_) {
    if (m_ == 0 || n_ == 0 || k_ == 0) return;
    switch (op_) {
      case Op::kNN: c.noalias() += a * b; break;
      case Op::kNT: c.noalias() += a * b.transpose(); break;
      case Op::kTN: c.noalias() += a.transpose() * b; break;
    }
    return;
  }
#if EIGEN_MAX_ALIGN_BYTES > 0
  // The kernel reads the packed blocks with aligned packet loads.
  if (reinterpret_cast<std::uintptr_t>(workspace) % EIGEN_MAX_ALIGN_BYTES != 0) {
    throw std::invalid_argument("Gemm::accumulate: workspace is not aligned to EIGEN_MAX_ALIGN_BYTES");
  }
#endif
  BorrowedBlocking blocking(mc_, nc_, kc_, workspace, workspace + padded(lhs_block_));
  // A transposed column-major operand is the same memory read as row-major with the same stride.
  switch (op_) {
    case Op::kNN:
      packed_product<Eigen::ColMajor, Eigen::ColMajor>(m_, n_, k_, a.data(), a.outerStride(), b.data(),
                                                       b.outerStride(), c.data(), c.outerStride(), blocking);
      break;
    case Op::kNT:
      packed_product<Eigen::ColMajor, Eigen::RowMajor>(m_, n_, k_, a.data(), a.outerStride(), b.data(),
                                                       b.outerStride(), c.data(), c.outerStride(), blocking);
      break;
    case Op::kTN:
      packed_product<Eigen::RowMajor, Eigen::ColMajor>(m_, n_, k_, a.data(), a.outerStride(), b.data(),
                                                       b.outerStride(), c.data(), c.outerStride(), blocking);
      break;
  }
}

}  // namespace es::nn
