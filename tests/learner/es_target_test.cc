#include "learner/es_target.h"

#include <gtest/gtest.h>

#include <cmath>

namespace es {
namespace {

Matrix make(int rows, int cols, std::initializer_list<float> values) {
  Matrix m(rows, cols);
  auto it = values.begin();
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m(r, c) = *it++;
  return m;
}

TEST(EsTarget, PerSampleStdByHand) {
  // Two samples, three critics. Sample 0: {1, 2, 4}: mean 7/3, sample var ((4/3)²+(1/3)²+(5/3)²)/2 = 7/3.
  // Sample 1: {3, 3, 3}: std 0.
  Matrix q = make(3, 2, {1, 3, 2, 3, 4, 3});
  Matrix v(1, 2);
  const float mean_std = penalized_next_value(q, {.alpha = 0.5f}, v);
  const float sd0 = std::sqrt(7.0f / 3.0f);
  EXPECT_NEAR(v(0), 1.0f - 0.5f * sd0, 1e-6);
  EXPECT_NEAR(v(1), 3.0f, 1e-6);
  EXPECT_NEAR(mean_std, sd0 / 2.0f, 1e-6);
}

TEST(EsTarget, PopulationStdDividesByK) {
  Matrix q = make(2, 1, {0, 2});  // population std 1, sample std sqrt(2)
  Matrix v(1, 1);
  EXPECT_NEAR(penalized_next_value(q, {.alpha = 1.0f, .sample_std = false}, v), 1.0f, 1e-6);
  EXPECT_NEAR(v(0), -1.0f, 1e-6);
  EXPECT_NEAR(penalized_next_value(q, {.alpha = 1.0f, .sample_std = true}, v), std::sqrt(2.0f), 1e-6);
  EXPECT_NEAR(v(0), -std::sqrt(2.0f), 1e-6);
}

TEST(EsTarget, BatchMeanModePenalizesEverySampleByTheMeanStd) {
  Matrix q = make(2, 2, {0, 5, 2, 5});  // stds (sample): sqrt(2), 0 -> mean sqrt(2)/2
  Matrix v(1, 2);
  const float mean_std = penalized_next_value(q, {.alpha = 2.0f, .std_mode = EsStdMode::kBatchMean}, v);
  EXPECT_NEAR(mean_std, std::sqrt(2.0f) / 2.0f, 1e-6);
  EXPECT_NEAR(v(0), 0.0f - 2.0f * mean_std, 1e-6);
  EXPECT_NEAR(v(1), 5.0f - 2.0f * mean_std, 1e-6);
}

TEST(EsTarget, AlphaZeroWithTwoCriticsIsTd3ClippedDoubleQ) {
  Matrix q = Matrix::Random(2, 64);
  Matrix r = Matrix::Random(1, 64);
  Matrix done = (Matrix::Random(1, 64).array() > 0.5f).cast<float>();
  Matrix v(1, 64), y(1, 64);
  penalized_next_value(q, {.alpha = 0.0f}, v);
  bootstrap_target(r, done, v, 0.99f, y);
  for (int j = 0; j < 64; ++j) {
    const float td3 = r(j) + 0.99f * (1.0f - done(j)) * std::min(q(0, j), q(1, j));
    EXPECT_FLOAT_EQ(y(j), td3) << "sample " << j;
  }
}

TEST(EsTarget, TerminatedStopsBootstrapButTruncationDoesNot) {
  Matrix r(1, 2), done(1, 2), v(1, 2), y(1, 2);
  r << 1.0f, 1.0f;
  done << 1.0f, 0.0f;  // the second is a time-limit cut: terminated = 0
  v << 10.0f, 10.0f;
  bootstrap_target(r, done, v, 0.9f, y);
  EXPECT_FLOAT_EQ(y(0), 1.0f);
  EXPECT_FLOAT_EQ(y(1), 10.0f);
}

TEST(EsTarget, RefusesSingleCriticAndWrongShapes) {
  Matrix v(1, 3);
  EXPECT_THROW(penalized_next_value(Matrix::Zero(1, 3), {}, v), std::invalid_argument);
  EXPECT_THROW(penalized_next_value(Matrix::Zero(2, 4), {}, v), std::invalid_argument);
}

TEST(EsTarget, LargerAlphaNeverRaisesTheTarget) {
  Matrix q = Matrix::Random(5, 32);
  Matrix a(1, 32), b(1, 32);
  penalized_next_value(q, {.alpha = 0.1f}, a);
  penalized_next_value(q, {.alpha = 1.0f}, b);
  EXPECT_TRUE((b.array() <= a.array()).all());
  EXPECT_TRUE((b.array() < a.array()).any());
}

}  // namespace
}  // namespace es
