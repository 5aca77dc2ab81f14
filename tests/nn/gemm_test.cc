#include "common/nn/gemm.h"

#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/nn/test_util.h"

namespace es::nn {
namespace {

using testing::random_matrix;

struct Shape {
  Eigen::Index m, n, k;
};

// Covers Eigen's coefficient-wise (tiny) and GEMV (m or n = 1) dispatch, rank-1 depth, odd sizes around the
// kernel's 48×4 register tile, and sizes large enough to be split into several cache blocks.
const Shape kShapes[] = {{3, 4, 5},    {1, 37, 29},  {41, 1, 23},   {33, 35, 1},   {48, 4, 16}, {49, 5, 17},
                         {256, 256, 11}, {6, 256, 256}, {256, 256, 256}, {301, 257, 700}, {1500, 96, 300}};

void check_op(Gemm::Op op) {
  Rng rng(static_cast<uint64_t>(op) + 10);
  for (const Shape& s : kShapes) {
    const bool ta = op == Gemm::Op::kTN, tb = op == Gemm::Op::kNT;
    // Operands live inside larger matrices so that outer strides differ from row counts.
    const Matrix a_big = random_matrix(rng, (ta ? s.k : s.m) + 3, (ta ? s.m : s.k) + 1);
    const Matrix b_big = random_matrix(rng, (tb ? s.n : s.k) + 2, (tb ? s.k : s.n) + 1);
    const auto a = a_big.block(1, 0, ta ? s.k : s.m, ta ? s.m : s.k);
    const auto b = b_big.block(2, 1, tb ? s.n : s.k, tb ? s.k : s.n);
    Matrix c_big = random_matrix(rng, s.m + 4, s.n + 2);
    const Matrix c_before = c_big;

    const Gemm gemm(op, s.m, s.n, s.k);
    Vector workspace(gemm.workspace_size());
    gemm.accumulate(a, b, c_big.block(4, 2, s.m, s.n), workspace.data());

    const Eigen::MatrixXd ad = a.cast<double>(), bd = b.cast<double>();
    const Eigen::MatrixXd opa = ta ? Eigen::MatrixXd(ad.transpose()) : ad;
    const Eigen::MatrixXd opb = tb ? Eigen::MatrixXd(bd.transpose()) : bd;
    const Eigen::MatrixXd want = c_before.block(4, 2, s.m, s.n).cast<double>() + opa * opb;
    const double err = (c_big.block(4, 2, s.m, s.n).cast<double>() - want).cwiseAbs().maxCoeff();
    // Entries are sums of k products of magnitude <= 1, so float rounding grows like sqrt(k) * 6e-8.
    EXPECT_LT(err, 1e-5 * (1.0 + std::sqrt(static_cast<double>(s.k))))
        << "op " << static_cast<int>(op) << " m=" << s.m << " n=" << s.n << " k=" << s.k;
    // Nothing outside the destination block is written.
    Matrix outside = c_big;
    outside.block(4, 2, s.m, s.n) = c_before.block(4, 2, s.m, s.n);
    EXPECT_EQ(outside, c_before) << "m=" << s.m << " n=" << s.n << " k=" << s.k;
  }
}

TEST(Gemm, AccumulatesAtimesB) { check_op(Gemm::Op::kNN); }
TEST(Gemm, AccumulatesAtimesBTransposed) { check_op(Gemm::Op::kNT); }
TEST(Gemm, AccumulatesATransposedTimesB) { check_op(Gemm::Op::kTN); }

TEST(Gemm, SmallProductsNeedNoWorkspace) {
  EXPECT_EQ(Gemm(Gemm::Op::kNN, 1, 256, 256).workspace_size(), 0);
  EXPECT_EQ(Gemm(Gemm::Op::kNN, 256, 1, 256).workspace_size(), 0);
  EXPECT_EQ(Gemm(Gemm::Op::kNN, 4, 5, 6).workspace_size(), 0);
  EXPECT_GT(Gemm(Gemm::Op::kNN, 256, 256, 256).workspace_size(), 0);
}

TEST(Gemm, ZeroDepthLeavesDestinationUnchanged) {
  const Gemm gemm(Gemm::Op::kNN, 30, 30, 0);
  Matrix a(30, 0), b(0, 30), c = Matrix::Constant(30, 30, 2.0f);
  gemm.accumulate(a, b, c, nullptr);
  EXPECT_EQ(c, Matrix::Constant(30, 30, 2.0f));
}

TEST(Gemm, RejectsWrongShapes) {
  const Gemm gemm(Gemm::Op::kNT, 30, 20, 10);
  Vector workspace(gemm.workspace_size());
  Matrix a(30, 10), b(10, 20), c(30, 20);  // b should be 20 × 10 for A·Bᵀ
  EXPECT_THROW(gemm.accumulate(a, b, c, workspace.data()), std::invalid_argument);
}

}  // namespace
}  // namespace es::nn
