#pragma once
// Matrix products for the MLP's hot loop that never touch the heap once planned. Eigen's own GEMM mallocs its
// packing buffers on every call once they pass EIGEN_STACK_ALLOCATION_LIMIT (128 KiB, reached by any 256-wide
// layer), so Gemm drives Eigen 3.4's blocked kernel directly, with the blocking sizes computed once per shape and
// the packing buffers owned by the caller.

#include <Eigen/Core>

#include "common/nn/types.h"

namespace es::nn {

// C (m × n) += op(A) · op(B), with every matrix float32 and column-major.
class Gemm {
 public:
  // Which operand, if either, enters the product transposed.
  enum class Op { kNN, kNT, kTN };

  Gemm() = default;
  // k is the depth: the columns of op(A), the rows of op(B).
  Gemm(Op op, Eigen::Index m, Eigen::Index n, Eigen::Index k);

  // Floats of scratch that accumulate() needs; the scratch must be aligned to EIGEN_MAX_ALIGN_BYTES, as the data
  // of any Vector is.
  Eigen::Index workspace_size() const { return packed_ ? padded(lhs_block_) + rhs_block_ : 0; }

  // c += op(a) · op(b); the shapes must be those given to the constructor.
  void accumulate(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b,
                  Eigen::Ref<Matrix> c, float* workspace) const;

 private:
  // Keeps the rhs packing buffer on the same alignment as the start of the workspace.
  static Eigen::Index padded(Eigen::Index floats) { return (floats + 15) / 16 * 16; }

  Op op_ = Op::kNN;
  Eigen::Index m_ = 0, n_ = 0, k_ = 0;
  Eigen::Index mc_ = 0, nc_ = 0, kc_ = 0;
  Eigen::Index lhs_block_ = 0, rhs_block_ = 0;
  // False where Eigen would take its matrix-vector or coefficient-wise path, which allocates nothing anyway.
  bool packed_ = false;
};

}  // namespace es::nn
