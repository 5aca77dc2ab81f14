#include "common/nn/gemm.h"

#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "tests/nn/test_util.h"

namespace es::nn {
namespace {

using testing::random_matrix;

struct Shape {
  Eigen::Index m, n, k;
};

// Covers Eigen's coefficient-wise (tiny) and GEMV (m or n = 1) dispatch, rank-1 depth, odd sizes around the
// kernel's 48×4 register tile, sizes large enough to be split into several cache blocks, and the products of
// acting for 1 to 4 envs, output layers narrower than a packet among them.
const Shape kShapes[] = {{3, 4, 5},     {1, 37, 29},     {41, 1, 23},    {33, 35, 1},     {48, 4, 16},
                         {49, 5, 17},   {256, 256, 11},  {6, 256, 256},  {256, 256, 256}, {301, 257, 700},
                         {1500, 96, 300}, {256, 1, 256}, {17, 1, 376},   {300, 1, 11},    {3, 1, 256},
                         {6, 2, 256},   {1, 1, 7},       {12, 1, 33},    {8, 2, 256},     {34, 1, 256},
                         {256, 3, 256}, {300, 4, 376},   {6, 4, 256},    {17, 3, 11},     {1, 4, 9}};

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

// The operands of one product, with the reference result of op(A)·op(B) in double.
struct Product {
  Matrix a, b;
  Eigen::MatrixXd ab;
};

Product random_product(Rng& rng, Gemm::Op op, const Shape& s) {
  const bool ta = op == Gemm::Op::kTN, tb = op == Gemm::Op::kNT;
  Product p{random_matrix(rng, ta ? s.k : s.m, ta ? s.m : s.k), random_matrix(rng, tb ? s.n : s.k, tb ? s.k : s.n), {}};
  const Eigen::MatrixXd ad = p.a.cast<double>(), bd = p.b.cast<double>();
  p.ab = (ta ? Eigen::MatrixXd(ad.transpose()) : ad) * (tb ? Eigen::MatrixXd(bd.transpose()) : bd);
  return p;
}

double tolerance(const Shape& s) { return 1e-5 * (1.0 + std::sqrt(static_cast<double>(s.k))); }

TEST(Gemm, EpiloguesFuseTheLayerTails) {
  Rng rng(20);
  for (Gemm::Op op : {Gemm::Op::kNN, Gemm::Op::kNT, Gemm::Op::kTN}) {
    for (const Shape& s : kShapes) {
      const Product p = random_product(rng, op, s);
      const Gemm gemm(op, s.m, s.n, s.k);
      Vector workspace(gemm.workspace_size());
      const Vector bias = random_matrix(rng, s.m, 1);
      Matrix c = random_matrix(rng, s.m, s.n);
      gemm.run(p.a, p.b, c, Epilogue::assign(), workspace.data());
      EXPECT_LT((c.cast<double>() - p.ab).cwiseAbs().maxCoeff(), tolerance(s)) << "assign m=" << s.m;

      gemm.run(p.a, p.b, c, Epilogue::bias_activation(Activation::kRelu, bias.data()), workspace.data());
      const Eigen::MatrixXd relu = (p.ab.colwise() + bias.cast<double>()).cwiseMax(0.0);
      EXPECT_LT((c.cast<double>() - relu).cwiseAbs().maxCoeff(), tolerance(s)) << "bias+relu m=" << s.m;

      gemm.run(p.a, p.b, c, Epilogue::bias_activation(Activation::kIdentity, bias.data()), workspace.data());
      const Eigen::MatrixXd biased = p.ab.colwise() + bias.cast<double>();
      EXPECT_LT((c.cast<double>() - biased).cwiseAbs().maxCoeff(), tolerance(s)) << "bias m=" << s.m;

      const Matrix post = random_matrix(rng, s.m, s.n, -0.9, 0.9);
      gemm.run(p.a, p.b, c, Epilogue::activation_grad(Activation::kTanh, post), workspace.data());
      const Eigen::MatrixXd grad = p.ab.array() * (1.0 - post.cast<double>().array().square());
      EXPECT_LT((c.cast<double>() - grad).cwiseAbs().maxCoeff(), tolerance(s)) << "tanh grad m=" << s.m;

      // A ReLU's post-activation: zero where the unit was off, which passes no gradient.
      const Matrix relu_post = post.cwiseMax(0.0f);
      gemm.run(p.a, p.b, c, Epilogue::activation_grad(Activation::kRelu, relu_post), workspace.data());
      const Eigen::MatrixXd relu_grad = (relu_post.array() > 0.0f).cast<double>() * p.ab.array();
      EXPECT_LT((c.cast<double>() - relu_grad).cwiseAbs().maxCoeff(), tolerance(s)) << "relu grad m=" << s.m;
    }
  }
}

// However the parts are shared out, every element of C comes out with the same bits: the property that makes
// training with any number of threads identical.
TEST(Gemm, PartsCoverTheProductAndGiveTheSameBits) {
  Rng rng(21);
  const Shape shapes[] = {{256, 256, 256}, {256, 256, 14}, {256, 14, 256}, {17, 256, 256}, {49, 5, 17},
                          {301, 257, 70},  {3, 256, 256},  {256, 256, 1},  {1, 256, 256},  {14, 256, 37}};
  for (Gemm::Op op : {Gemm::Op::kNN, Gemm::Op::kNT, Gemm::Op::kTN}) {
    for (const Shape& s : shapes) {
      const Product p = random_product(rng, op, s);
      const Gemm gemm(op, s.m, s.n, s.k);
      const Matrix post = random_matrix(rng, s.m, s.n, -0.9, 0.9);
      const Epilogue ep = Epilogue::activation_grad(Activation::kTanh, post);
      Vector workspace(gemm.workspace_size());
      Matrix whole(s.m, s.n);
      gemm.run(p.a, p.b, whole, ep, workspace.data());
      for (int parts : {2, 3, 8}) {
        Matrix shared = Matrix::Constant(s.m, s.n, std::nanf(""));
        for (int part = 0; part < parts; ++part) gemm.run(p.a, p.b, shared, ep, workspace.data(), part, parts);
        EXPECT_TRUE((shared.array() == whole.array()).all())
            << "op " << static_cast<int>(op) << " m=" << s.m << " n=" << s.n << " k=" << s.k << " parts " << parts;
      }
    }
  }
}

// A weight gradient of few rows (A·Bᵀ: an actor's output layer) is computed as its transpose on full packets; its
// bits are those the tiles give it directly, which a product with an epilogue of its own still runs on (the identity's
// gradient multiplies by one), for any share of the parts; accumulating adds the old entry to them.
TEST(Gemm, AWeightGradientOfFewRowsGetsTheTilesBits) {
  Rng rng(23);
  const Shape shapes[] = {{2, 256, 256},  {3, 256, 256},  {6, 256, 37}, {8, 64, 256}, {16, 256, 256},
                          {17, 256, 256}, {34, 257, 100}, {40, 300, 1}, {3, 4, 5},    {12, 13, 263}};
  for (const Shape& s : shapes) {
    const Product p = random_product(rng, Gemm::Op::kNT, s);
    const Gemm gemm(Gemm::Op::kNT, s.m, s.n, s.k);
    Vector workspace(gemm.workspace_size());
    const Matrix ones = Matrix::Ones(s.m, s.n);
    Matrix tiles(s.m, s.n);
    gemm.run(p.a, p.b, tiles, Epilogue::activation_grad(Activation::kIdentity, ones), workspace.data());
    EXPECT_LT((tiles.cast<double>() - p.ab).cwiseAbs().maxCoeff(), tolerance(s)) << "m=" << s.m << " n=" << s.n;
    const Matrix before = random_matrix(rng, s.m, s.n);
    const Matrix sum = (before.array() + tiles.array()).matrix();
    for (int parts : {1, 2, 3, 8}) {
      Matrix assigned = Matrix::Constant(s.m, s.n, std::nanf("")), accumulated = before;
      for (int part = 0; part < parts; ++part) {
        gemm.run(p.a, p.b, assigned, Epilogue::assign(), workspace.data(), part, parts);
        gemm.run(p.a, p.b, accumulated, Epilogue::accumulate(), workspace.data(), part, parts);
      }
      EXPECT_TRUE((assigned.array() == tiles.array()).all()) << "m=" << s.m << " n=" << s.n << " parts " << parts;
      EXPECT_TRUE((accumulated.array() == sum.array()).all()) << "m=" << s.m << " n=" << s.n << " parts " << parts;
    }
  }
}

// A long depth (a weight gradient over many samples) runs in blocks, each chain going on from its sum so far; its bits
// are those of one pass, which accumulating into C still takes (0 + x is x).
TEST(Gemm, ALongDepthInBlocksGetsTheBitsOfOnePass) {
  Rng rng(24);
  const Shape shapes[] = {{256, 256, 1300}, {64, 30, 1025}, {301, 7, 2048}, {17, 256, 600}};
  for (Gemm::Op op : {Gemm::Op::kNN, Gemm::Op::kNT, Gemm::Op::kTN}) {
    for (const Shape& s : shapes) {
      const Product p = random_product(rng, op, s);
      const Gemm gemm(op, s.m, s.n, s.k);
      Vector workspace(gemm.workspace_size());
      const Vector bias = random_matrix(rng, s.m, 1);
      Matrix one_pass = Matrix::Zero(s.m, s.n);
      gemm.run(p.a, p.b, one_pass, Epilogue::accumulate(), workspace.data());
      EXPECT_LT((one_pass.cast<double>() - p.ab).cwiseAbs().maxCoeff(), tolerance(s)) << "m=" << s.m << " k=" << s.k;
      const Matrix relu = (one_pass.colwise() + bias).cwiseMax(0.0f);
      for (int parts : {1, 2, 3}) {
        Matrix assigned = Matrix::Constant(s.m, s.n, std::nanf("")), activated = assigned;
        for (int part = 0; part < parts; ++part) {
          gemm.run(p.a, p.b, assigned, Epilogue::assign(), workspace.data(), part, parts);
          gemm.run(p.a, p.b, activated, Epilogue::bias_activation(Activation::kRelu, bias.data()), workspace.data(),
                   part, parts);
        }
        EXPECT_TRUE((assigned.array() == one_pass.array()).all())
            << "op " << static_cast<int>(op) << " m=" << s.m << " n=" << s.n << " k=" << s.k << " parts " << parts;
        EXPECT_TRUE((activated.array() == relu.array()).all())
            << "op " << static_cast<int>(op) << " m=" << s.m << " n=" << s.n << " k=" << s.k << " parts " << parts;
      }
    }
  }
}

// A batch of one (an actor acting) runs the vector kernel, on full or narrow packets (acting_packets), one of two the
// vector kernel on narrow packets and the tiles on full ones, and one of three or four the blocked kernel's narrow
// tiles; each gets the bits the blocked kernel gives those columns in a larger batch: so an action never depends on how
// many observations were evaluated with it. An actor's output layer, narrower than a packet, takes the dot products at
// any batch, with the same guarantee. Every activation's forward tail is covered: ELU's differs between widths.
TEST(Gemm, UpToFourColumnsGetTheBitsOfTheSameColumnsInABatch) {
  const ActingPackets cpu_default = acting_packets();
  for (const ActingPackets width : {ActingPackets::kFull, ActingPackets::kNarrow}) {
    set_acting_packets(width);
    Rng rng(22);
    for (const Eigen::Index m : {2, 3, 6, 8, 9, 15, 16, 17, 40, 64, 256, 300}) {
      for (const Eigen::Index k : {1, 11, 256, 263}) {
        const Matrix a = random_matrix(rng, m, k), b = random_matrix(rng, k, 9);
        const Vector bias = random_matrix(rng, m, 1);
        const Matrix post = random_matrix(rng, m, 9, -0.9, 0.9);
        const Gemm batch(Gemm::Op::kNN, m, 9, k);
        ASSERT_TRUE(batch.splits());
        for (const Eigen::Index n : {1, 2, 3, 4}) {
          const Gemm few(Gemm::Op::kNN, m, n, k);
          Vector workspace(std::max(batch.workspace_size(), few.workspace_size()));
          const Epilogue epilogues[] = {Epilogue::bias_activation(Activation::kTanh, bias.data()),
                                        Epilogue::bias_activation(Activation::kElu, bias.data()),
                                        Epilogue::bias_activation(Activation::kRelu, bias.data()),
                                        Epilogue::bias_activation(Activation::kIdentity, bias.data()),
                                        Epilogue::activation_grad(Activation::kElu, post),
                                        Epilogue::activation_grad(Activation::kTanh, post),
                                        Epilogue::accumulate(),
                                        Epilogue::assign()};
          for (const Epilogue& ep : epilogues) {
            Matrix all = post, columns = post.middleCols(4, n);
            batch.run(a, b, all, ep, workspace.data());
            Epilogue ep_few = ep;  // post's columns 4…
            if (ep.kind == Epilogue::Kind::kActivationGrad) ep_few.aux += 4 * post.outerStride();
            few.run(a, b.middleCols(4, n), columns, ep_few, workspace.data());
            EXPECT_TRUE((columns.array() == all.middleCols(4, n).array()).all())
                << "m=" << m << " k=" << k << " n=" << n << " epilogue " << static_cast<int>(ep.kind) << " activation "
                << to_string(ep.activation) << (width == ActingPackets::kNarrow ? ", narrow" : ", full") << " packets";
          }
        }
      }
    }
  }
  set_acting_packets(cpu_default);
}

// Scratch is what a path packs: the tiles a row panel, the dot products A's rows, a transposed product itself, the
// rest nothing.
TEST(Gemm, WorkspaceIsWhatThePathPacks) {
  EXPECT_EQ(Gemm(Gemm::Op::kNN, 256, 1, 256).workspace_size(), 0);  // the vector path reads A in place
  EXPECT_EQ(Gemm(Gemm::Op::kTN, 3, 256, 256).workspace_size(), 0);  // Aᵀ's rows are A's columns
  EXPECT_GE(Gemm(Gemm::Op::kNN, 3, 256, 256).workspace_size(), 3 * 256);
  EXPECT_GE(Gemm(Gemm::Op::kNT, 3, 256, 256).workspace_size(), 3 * 256);  // the transpose, B·Aᵀ
  EXPECT_EQ(Gemm(Gemm::Op::kNT, 1, 256, 256).workspace_size(), 0);        // Eigen's matrix-vector product
  EXPECT_EQ(Gemm(Gemm::Op::kNT, 3, 2, 5).workspace_size(), 0);            // Eigen's coefficient-wise one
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
