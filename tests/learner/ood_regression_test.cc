#include "learner/ood_regression.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "common/rng.h"

namespace es {
namespace {

TEST(OodRegression, PseudoTargetIsTheMinOverCriticsOfTheMaxOverDrawsByHand) {
  // Two critics, two states, three draws each (draw d of state j in column 2d + j).
  Matrix q(2, 6);
  q << 1, 5, 4, 2, 0, 3,  //
      2, 9, 3, 1, 7, -1;
  Matrix y;
  pseudo_targets(q, 3, &y);
  ASSERT_EQ(y.cols(), 2);
  EXPECT_EQ(y(0, 0), 4.0f);  // critic 0: max(1, 4, 0) = 4; critic 1: max(2, 3, 7) = 7
  EXPECT_EQ(y(0, 1), 5.0f);  // critic 0: max(5, 2, 3) = 5; critic 1: max(9, 1, −1) = 9
  EXPECT_THROW(pseudo_targets(q, 4, &y), std::invalid_argument);
}

TEST(OodRegression, LossAndGradientOnTheOodColumns) {
  OodRegression reg;
  reg.lambda = 0.7f;
  reg.targets.resize(1, 3);
  reg.targets << 1, 2, 3;
  Matrix q(1, 5), grad = Matrix::Constant(1, 5, 0.25f);
  q << 9, 9, 2, 2, 0;  // two data columns, then the three OOD ones
  const float loss = reg.add_loss(q, 2, &grad);
  // (1 − 0.7)·mean((2−1)², (2−2)², (0−3)²) = 0.3·10/3.
  EXPECT_NEAR(loss, 1.0f, 1e-6f);
  EXPECT_EQ(grad(0, 0), 0.25f) << "the data columns are the ensemble's to weigh";
  EXPECT_NEAR(grad(0, 2) - 0.25f, 2 * 0.3f * 1 / 3, 1e-6f);
  EXPECT_NEAR(grad(0, 3) - 0.25f, 0.0f, 1e-6f);
  EXPECT_NEAR(grad(0, 4) - 0.25f, 2 * 0.3f * -3 / 3, 1e-6f);
  EXPECT_FLOAT_EQ(reg.data_weight(), 0.7f);
  Matrix short_q(1, 4);
  EXPECT_THROW(reg.add_loss(short_q, 2, &grad), std::invalid_argument);
}

}  // namespace
}  // namespace es
