#include "learner/conservative_penalty.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "common/rng.h"

namespace es {
namespace {

// P = w · mean_j [log Σ_n exp(q_nj − log μ_nj) − q_j], in double, straight from the definition.
double penalty_by_definition(const Matrix& q, const Matrix& log_density, double weight) {
  const Eigen::Index b = q.cols() - log_density.cols(), s = log_density.cols() / b;
  double total = 0.0;
  for (Eigen::Index j = 0; j < b; ++j) {
    double sum = 0.0;
    for (Eigen::Index n = 0; n < s; ++n) sum += std::exp(double{q(0, b + n * b + j)} - log_density(0, n * b + j));
    total += std::log(sum) - q(0, j);
  }
  return weight * total / static_cast<double>(b);
}

TEST(ConservativePenalty, ValueAndGradientByHand) {
  // Two states, two proposals each, log μ = 0: state 0 has data 1 and proposals 0.5, 1.5; state 1 data 2 and 3, 1.
  Matrix q(1, 6), log_density = Matrix::Zero(1, 4), grad = Matrix::Zero(1, 6);
  q << 1, 2, 0.5, 3, 1.5, 1;
  const float p = add_conservative_penalty(q, log_density, 2.0f, &grad);
  // log(e^0.5 + e^1.5) = 1.81326, log(e^3 + e^1) = 3.12693; P = 2/2 · (0.81326 + 1.12693).
  EXPECT_NEAR(p, 1.94019, 1e-4);
  EXPECT_NEAR(grad(0, 0), -1.0, 1e-6);  // −w/B on each data value
  EXPECT_NEAR(grad(0, 1), -1.0, 1e-6);
  // w/B times each state's softmax: e^0.5/(e^0.5 + e^1.5) = 0.26894 and so on.
  EXPECT_NEAR(grad(0, 2), 0.26894, 1e-5);
  EXPECT_NEAR(grad(0, 4), 0.73106, 1e-5);
  EXPECT_NEAR(grad(0, 3), 0.88080, 1e-5);
  EXPECT_NEAR(grad(0, 5), 0.11920, 1e-5);
}

TEST(ConservativePenalty, LogDensityWeighsEachProposal) {
  // A proposal drawn where μ is e times denser counts e times less: log μ = 1 shifts its term by −1.
  Matrix q(1, 3), log_density(1, 2), grad = Matrix::Zero(1, 3);
  q << 0, 2, 2;
  log_density << 1, 0;
  const float p = add_conservative_penalty(q, log_density, 1.0f, &grad);
  EXPECT_NEAR(p, std::log(std::exp(1.0) + std::exp(2.0)), 1e-5);
  EXPECT_NEAR(grad(0, 1), std::exp(1.0) / (std::exp(1.0) + std::exp(2.0)), 1e-6);
}

TEST(ConservativePenalty, GradientIsTheFiniteDifferenceOfTheValueAndAddsToWhatIsThere) {
  Rng rng(4);
  const int b = 5, s = 6;
  Matrix q(1, (1 + s) * b), log_density(1, s * b);
  // Values spread over tens of units, as critics' are: the log-sum-exp must stay finite and exact.
  for (Eigen::Index i = 0; i < q.size(); ++i) q.data()[i] = static_cast<float>(40 * rng.normal());
  for (Eigen::Index i = 0; i < log_density.size(); ++i) log_density.data()[i] = static_cast<float>(rng.normal());
  Matrix grad = Matrix::Constant(1, q.cols(), 0.5f);
  const float p = add_conservative_penalty(q, log_density, 5.0f, &grad);
  EXPECT_NEAR(p, penalty_by_definition(q, log_density, 5.0), 1e-3 * std::abs(p));
  for (Eigen::Index c = 0; c < q.cols(); ++c) {
    const double h = 1e-2;
    Matrix up = q, down = q;
    up(0, c) += static_cast<float>(h);
    down(0, c) -= static_cast<float>(h);
    const double fd = (penalty_by_definition(up, log_density, 5.0) - penalty_by_definition(down, log_density, 5.0)) /
                      (2 * h);
    EXPECT_NEAR(grad(0, c) - 0.5f, fd, 1e-3) << "column " << c;
  }
}

TEST(ConservativePenalty, RefusesProposalsThatAreNotWholeBlocks) {
  Matrix q(1, 7), log_density(1, 5), grad(1, 7);
  EXPECT_THROW(add_conservative_penalty(q, log_density, 1.0f, &grad), std::invalid_argument);
  Matrix short_grad(1, 5), fits = Matrix::Zero(1, 4), grad_fits = Matrix::Zero(1, 6);
  EXPECT_THROW(add_conservative_penalty(Matrix::Zero(1, 6), fits, 1.0f, &short_grad), std::invalid_argument);
  EXPECT_NO_THROW(add_conservative_penalty(Matrix::Zero(1, 6), fits, 1.0f, &grad_fits));
}

ActionBox box_of(std::vector<double> lo, std::vector<double> hi) { return ActionBox(lo, hi); }

TEST(ConservativePenalty, UniformProposalsFillTheBoxWithItsDensity) {
  const ActionBox box = box_of({-1, 0}, {1, 4});
  ConservativePenalty p;
  p.actions = Matrix::Constant(2, 4000, 9);
  p.log_density = Matrix::Constant(1, 4000, 9);
  Rng rng(1);
  uniform_proposals(box, rng, 1000, 3000, &p);
  EXPECT_EQ(p.actions(0, 999), 9.0f) << "a column outside the range was written";
  double mean1 = 0.0;
  for (Eigen::Index c = 1000; c < 4000; ++c) {
    ASSERT_GE(p.actions(0, c), -1.0f);
    ASSERT_LE(p.actions(0, c), 1.0f);
    ASSERT_GE(p.actions(1, c), 0.0f);
    ASSERT_LE(p.actions(1, c), 4.0f);
    EXPECT_FLOAT_EQ(p.log_density(0, c), -std::log(8.0f));  // 1 / (2 · 4)
    mean1 += p.actions(1, c) / 3000.0;
  }
  EXPECT_NEAR(mean1, 2.0, 0.1);
}

TEST(ConservativePenalty, GaussianProposalsAreDrawsAroundTheMeanWithTheirDensity) {
  const ActionBox box = box_of({-10, -10}, {10, 1});
  Matrix mean(2, 3);
  mean << 0.5, -1, 2,  //
      0, 0.5, 0.9;
  Vector sigma(2);
  sigma << 0.2f, 0.4f;
  const int n = 2000;
  ConservativePenalty p;
  p.actions = Matrix::Zero(2, n * 3);
  p.log_density = Matrix::Zero(1, n * 3);
  Rng rng(2);
  gaussian_proposals(mean, sigma, box, rng, n, 0, &p);
  double m0 = 0, v0 = 0;  // state 0, dimension 0, over its n draws (columns draw·3 + 0)
  for (int d = 0; d < n; ++d) m0 += p.actions(0, d * 3) / n;
  for (int d = 0; d < n; ++d) v0 += std::pow(p.actions(0, d * 3) - m0, 2) / n;
  EXPECT_NEAR(m0, 0.5, 0.02);
  EXPECT_NEAR(std::sqrt(v0), 0.2, 0.01);
  int clipped = 0;
  for (int d = 0; d < n; ++d) {
    const Eigen::Index c = d * 3 + 2;  // state 2 sits 0.1 under dimension 1's face at 1
    clipped += p.actions(1, c) == 1.0f;
    ASSERT_LE(p.actions(1, c), 1.0f);
    if (p.actions(1, c) == 1.0f) continue;
    double expected = 0;  // the Gaussian's log-density at the unclipped draw
    for (int i = 0; i < 2; ++i) {
      const double z = (p.actions(i, c) - mean(i, 2)) / sigma[i];
      expected += -0.5 * z * z - std::log(sigma[i]) - 0.5 * std::log(2 * std::numbers::pi);
    }
    EXPECT_NEAR(p.log_density(0, c), expected, 1e-3);
  }
  EXPECT_NEAR(clipped / double(n), 0.40, 0.04) << "P(N(0, 0.4²) > 0.1) ≈ 0.40 of the draws land on the face";
}

}  // namespace
}  // namespace es
