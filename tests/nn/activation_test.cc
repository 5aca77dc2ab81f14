#include "common/nn/activation.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/nn/test_util.h"

namespace es::nn {
namespace {

using testing::random_matrix;

constexpr Activation kAll[] = {Activation::kIdentity, Activation::kRelu, Activation::kElu, Activation::kTanh};

double reference(Activation a, double x) {
  switch (a) {
    case Activation::kIdentity: return x;
    case Activation::kRelu: return x > 0 ? x : 0;
    case Activation::kElu: return x > 0 ? x : std::expm1(x);
    case Activation::kTanh: return std::tanh(x);
  }
  return 0;
}

TEST(Activation, ForwardMatchesReferenceValues) {
  Rng rng(1);
  const Matrix pre = random_matrix(rng, 7, 13, -4.0, 4.0);
  for (Activation a : kAll) {
    Matrix post(7, 13);
    apply_activation(a, pre, post);
    for (Eigen::Index i = 0; i < pre.size(); ++i) {
      const double want = reference(a, pre.data()[i]);
      EXPECT_NEAR(post.data()[i], want, 1e-6 * (1.0 + std::abs(want))) << to_string(a) << " at " << pre.data()[i];
    }
  }
}

TEST(Activation, ForwardSpecialPoints) {
  Matrix pre(1, 4);
  pre << -1.0f, 0.0f, 1.0f, 100.0f;
  Matrix post(1, 4);
  apply_activation(Activation::kRelu, pre, post);
  EXPECT_EQ(post(0, 0), 0.0f);
  EXPECT_EQ(post(0, 1), 0.0f);
  EXPECT_EQ(post(0, 3), 100.0f);
  apply_activation(Activation::kElu, pre, post);
  EXPECT_NEAR(post(0, 0), std::exp(-1.0) - 1.0, 1e-7);
  EXPECT_EQ(post(0, 1), 0.0f);
  EXPECT_EQ(post(0, 2), 1.0f);
  EXPECT_EQ(post(0, 3), 100.0f);  // no overflow from exp on the positive side
  apply_activation(Activation::kTanh, pre, post);
  EXPECT_NEAR(post(0, 3), 1.0f, 1e-7);
}

// Each activation acts element-wise, so perturbing every entry at once gives every entry's derivative.
TEST(Activation, BackwardMatchesCentralDifferences) {
  Rng rng(2);
  for (Activation a : kAll) {
    Matrix pre = random_matrix(rng, 9, 11, -3.0, 3.0);
    // ReLU has a kink at 0 that a finite difference must not straddle.
    for (Eigen::Index i = 0; i < pre.size(); ++i) {
      if (std::abs(pre.data()[i]) < 0.05f) pre.data()[i] = 0.5f;
    }
    const Matrix grad_post = random_matrix(rng, 9, 11);
    Matrix post(9, 11), grad_pre(9, 11);
    apply_activation(a, pre, post);
    activation_backward(a, post, grad_post, grad_pre);

    const float eps = 1e-3f;
    Matrix up = pre.array() + eps, down = pre.array() - eps;
    Matrix post_up(9, 11), post_down(9, 11);
    apply_activation(a, up, post_up);
    apply_activation(a, down, post_down);
    for (Eigen::Index i = 0; i < pre.size(); ++i) {
      const double slope = (static_cast<double>(post_up.data()[i]) - post_down.data()[i]) /
                           (static_cast<double>(up.data()[i]) - down.data()[i]);
      const double want = slope * grad_post.data()[i];
      EXPECT_NEAR(grad_pre.data()[i], want, 1e-3 * (1.0 + std::abs(want)))
          << to_string(a) << " at x = " << pre.data()[i];
    }
  }
}

TEST(Activation, ReluGradientIsZeroAtAndBelowZero) {
  Matrix pre(1, 3);
  pre << -2.0f, 0.0f, 2.0f;
  Matrix post(1, 3), grad(1, 3);
  apply_activation(Activation::kRelu, pre, post);
  activation_backward(Activation::kRelu, post, Matrix::Constant(1, 3, 5.0f), grad);
  EXPECT_EQ(grad(0, 0), 0.0f);
  EXPECT_EQ(grad(0, 1), 0.0f);
  EXPECT_EQ(grad(0, 2), 5.0f);
}

TEST(Activation, InPlaceGivesSameResult) {
  Rng rng(3);
  for (Activation a : kAll) {
    const Matrix pre = random_matrix(rng, 5, 6, -2.0, 2.0);
    Matrix post(5, 6);
    apply_activation(a, pre, post);
    Matrix in_place = pre;
    apply_activation(a, in_place, in_place);
    EXPECT_EQ(in_place, post) << to_string(a);

    const Matrix grad_post = random_matrix(rng, 5, 6);
    Matrix grad_pre(5, 6);
    activation_backward(a, post, grad_post, grad_pre);
    Matrix grad_in_place = grad_post;
    activation_backward(a, post, grad_in_place, grad_in_place);
    EXPECT_EQ(grad_in_place, grad_pre) << to_string(a);
  }
}

// Every element goes through the same packet instructions wherever it sits, so splitting a matrix into blocks
// (as the threads of a layer do) never changes a bit.
TEST(Activation, ResultsDoNotDependOnHowTheMatrixIsSplit) {
  Rng rng(6);
  const Matrix pre = random_matrix(rng, 37, 3, -3.0, 3.0);
  const Matrix grad_post = random_matrix(rng, 37, 3);
  for (Activation a : kAll) {
    Matrix post(37, 3), grad_pre(37, 3);
    apply_activation(a, pre, post);
    activation_backward(a, post, grad_post, grad_pre);
    Matrix post_parts(37, 3), grad_parts(37, 3);
    const Eigen::Index cuts[] = {0, 5, 21, 37};
    for (int i = 0; i < 3; ++i) {
      const Eigen::Index r = cuts[i], n = cuts[i + 1] - cuts[i];
      apply_activation(a, pre.middleRows(r, n), post_parts.middleRows(r, n));
      activation_backward(a, post.middleRows(r, n), grad_post.middleRows(r, n), grad_parts.middleRows(r, n));
    }
    EXPECT_EQ(post_parts, post) << to_string(a);
    EXPECT_EQ(grad_parts, grad_pre) << to_string(a);
  }
}

TEST(Activation, WorksOnBlocksWithOuterStride) {
  Rng rng(4);
  const Matrix big = random_matrix(rng, 10, 8, -2.0, 2.0);
  Matrix out = Matrix::Zero(10, 8);
  apply_activation(Activation::kTanh, big.block(2, 1, 5, 4), out.block(2, 1, 5, 4));
  EXPECT_TRUE(out.block(2, 1, 5, 4).isApprox(big.block(2, 1, 5, 4).array().tanh().matrix()));
  EXPECT_EQ(out.block(0, 0, 2, 8), Matrix::Zero(2, 8));
}

TEST(Activation, ShapeMismatchThrows) {
  Matrix pre(3, 4), out(4, 3);
  EXPECT_THROW(apply_activation(Activation::kRelu, pre, out), std::invalid_argument);
  Matrix post(3, 4), grad_post(3, 4), grad_pre(3, 5);
  EXPECT_THROW(activation_backward(Activation::kRelu, post, grad_post, grad_pre), std::invalid_argument);
}

TEST(Activation, NamesRoundTrip) {
  for (Activation a : kAll) EXPECT_EQ(activation_from_string(to_string(a)), a);
  EXPECT_EQ(activation_from_string("relu"), Activation::kRelu);
  EXPECT_EQ(to_string(Activation::kTanh), "tanh");
}

TEST(Activation, UnknownNameThrowsWithTheName) {
  try {
    activation_from_string("gelu");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'gelu'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("relu"), std::string::npos) << e.what();
  }
  EXPECT_THROW(activation_from_string("ReLU"), std::invalid_argument);
  EXPECT_THROW(activation_from_string(""), std::invalid_argument);
}

}  // namespace
}  // namespace es::nn
