#include "common/nn/loss.h"

#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/nn/test_util.h"

namespace es::nn {
namespace {

using testing::random_matrix;

TEST(MseLoss, ValueIsMeanOfSquares) {
  Matrix pred(2, 2), target(2, 2), grad(2, 2);
  pred << 1, 2, 3, 4;
  target << 0, 2, 5, 1;
  // Differences 1, 0, -2, 3: squares sum to 14 over 4 elements.
  EXPECT_FLOAT_EQ(mse_loss(pred, target, grad), 3.5f);
  Matrix want(2, 2);
  want << 0.5f, 0.0f, -1.0f, 1.5f;  // 2 d / 4
  EXPECT_EQ(grad, want);
}

TEST(MseLoss, GradientMatchesCentralDifferences) {
  Rng rng(3);
  Matrix pred = random_matrix(rng, 3, 17, -2.0, 2.0);
  const Matrix target = random_matrix(rng, 3, 17, -2.0, 2.0);
  Matrix grad(3, 17), scratch(3, 17);
  mse_loss(pred, target, grad);
  const float eps = 1e-2f;
  for (Eigen::Index i = 0; i < pred.size(); ++i) {
    const float orig = pred.data()[i];
    pred.data()[i] = orig + eps;
    const double up = mse_loss(pred, target, scratch);
    pred.data()[i] = orig - eps;
    const double down = mse_loss(pred, target, scratch);
    pred.data()[i] = orig;
    const double numeric = (up - down) / ((orig + eps) - static_cast<double>(orig - eps));
    // The loss is quadratic, so central differences are exact but for rounding.
    EXPECT_NEAR(grad.data()[i], numeric, 2e-4 + 1e-3 * std::abs(numeric)) << "element " << i;
  }
}

TEST(MseLoss, GradientMayAliasPrediction) {
  Rng rng(4);
  const Matrix pred = random_matrix(rng, 2, 9);
  const Matrix target = random_matrix(rng, 2, 9);
  Matrix grad(2, 9);
  const float loss = mse_loss(pred, target, grad);
  Matrix in_place = pred;
  EXPECT_EQ(mse_loss(in_place, target, in_place), loss);
  EXPECT_EQ(in_place, grad);
}

TEST(MseLoss, ShapeMismatchThrows) {
  Matrix pred(2, 3), target(3, 2), grad(2, 3);
  EXPECT_THROW(mse_loss(pred, target, grad), std::invalid_argument);
  Matrix target_ok(2, 3), grad_bad(2, 2);
  EXPECT_THROW(mse_loss(pred, target_ok, grad_bad), std::invalid_argument);
  Matrix empty(0, 0);
  EXPECT_THROW(mse_loss(empty, empty, empty), std::invalid_argument);
}

}  // namespace
}  // namespace es::nn
