#include "learner/sac.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>

#include "common/policy.h"
#include "learner/tanh_gaussian.h"
#include "tests/learner/bandit.h"

namespace es {
namespace {

using testing::behaviour_bandit;
using testing::contextual_bandit;
using testing::policy_error;

ActionBox make_box(std::vector<double> lo, std::vector<double> hi) { return ActionBox(lo, hi); }

// L = Σ w_a ⊙ a + Σ w_lp ⊙ log π as a function of the network output, at fixed ε, in double for the differences.
double weighted_loss(const Matrix& net_out, const ActionBox& box, const Matrix& noise, const Matrix& w_a,
                     const Matrix& w_lp, const TanhGaussianLimits& limits = {}) {
  TanhGaussianDraw d;
  d.noise = noise;
  evaluate_tanh_gaussian(net_out, box, &d, limits);
  return (d.action.cast<double>().array() * w_a.cast<double>().array()).sum() +
         (d.log_prob.cast<double>().array() * w_lp.cast<double>().array()).sum();
}

TEST(TanhGaussian, LogProbMatchesTheDensityOfTheSquashedGaussian) {
  // One dimension, box [−2, 2]: a = 2·tanh(u), u ~ N(μ, σ). log p(a) = log N(u) − log(2·(1 − tanh²u)).
  const ActionBox box = make_box({-2.0}, {2.0});
  Matrix out(2, 1);
  out << 0.3f, std::log(0.7f);
  TanhGaussianDraw d;
  d.noise = Matrix::Constant(1, 1, 0.4f);
  evaluate_tanh_gaussian(out, box, &d);
  const double u = 0.3 + 0.7 * 0.4;
  const double log_normal = -0.5 * 0.4 * 0.4 - std::log(0.7) - 0.5 * std::log(2 * M_PI);
  const double expected = log_normal - std::log(2.0 * (1 - std::tanh(u) * std::tanh(u)) + 2e-6);
  EXPECT_NEAR(d.action(0), 2.0 * std::tanh(u), 1e-6);
  EXPECT_NEAR(d.log_prob(0), expected, 1e-4);
}

TEST(TanhGaussian, DensityIntegratesToOneOverTheBox) {
  // ∫ p(a) da over the box by the change of variables must be 1: check numerically on a fine grid.
  const ActionBox box = make_box({-1.0}, {1.0});
  Matrix out(2, 1);
  out << -0.5f, std::log(0.8f);
  double integral = 0;
  const int n = 20000;
  for (int i = 1; i < n; ++i) {
    const double a = -1.0 + 2.0 * i / n;
    // ε that produces this action: u = atanh(a), ε = (u − μ)/σ.
    TanhGaussianDraw d;
    d.noise = Matrix::Constant(1, 1, static_cast<float>((std::atanh(a) + 0.5) / 0.8));
    evaluate_tanh_gaussian(out, box, &d);
    integral += std::exp(d.log_prob(0)) * (2.0 / n);
  }
  EXPECT_NEAR(integral, 1.0, 2e-3);
}

// The head's backward pass against central differences of weighted_loss, at the given clamps; out(a + 1, 2) lies
// below every log σ clamp, and out(0, 1) is mean_outside.
void check_backward_against_finite_differences(const TanhGaussianLimits& limits, float mean_outside) {
  const ActionBox box = make_box({-1.0, -0.4, 0.0}, {1.0, 0.4, 2.0});  // asymmetric box on purpose
  Rng rng(5);
  const int a = 3, b = 4;
  Matrix out(2 * a, b), noise(a, b), w_a(a, b), w_lp(1, b);
  for (Eigen::Index i = 0; i < out.size(); ++i) out(i) = static_cast<float>(rng.uniform(-1, 1));
  out(a + 1, 2) = -25.0f;
  out(0, 1) = mean_outside;
  for (Eigen::Index i = 0; i < noise.size(); ++i) noise(i) = static_cast<float>(rng.normal());
  out(a, 1) = 1.5f;  // a wide σ that brings u = μ + σε back from tanh's flat tails, where a clamp would not show
  noise(0, 1) = -2.0f;
  for (Eigen::Index i = 0; i < w_a.size(); ++i) w_a(i) = static_cast<float>(rng.uniform(-1, 1));
  for (Eigen::Index i = 0; i < w_lp.size(); ++i) w_lp(i) = static_cast<float>(rng.uniform(-1, 1));
  TanhGaussianDraw d;
  d.noise = noise;
  evaluate_tanh_gaussian(out, box, &d, limits);
  Matrix grad;
  tanh_gaussian_backward(d, box, w_a, w_lp, &grad);
  for (Eigen::Index i = 0; i < out.size(); ++i) {
    Matrix plus = out, minus = out;
    const float h = 1e-2f;
    plus(i) += h;
    minus(i) -= h;
    const double fd = (weighted_loss(plus, box, noise, w_a, w_lp, limits) -
                       weighted_loss(minus, box, noise, w_a, w_lp, limits)) / (2 * h);
    EXPECT_NEAR(grad(i), fd, 2e-3 + 2e-2 * std::fabs(fd)) << "output entry " << i;
  }
  EXPECT_EQ(grad(a + 1, 2), 0.0f);
}

TEST(TanhGaussian, BackwardMatchesFiniteDifferences) {
  check_backward_against_finite_differences(TanhGaussianLimits{}, 0.5f);
}

TEST(TanhGaussian, BackwardMatchesFiniteDifferencesAtMcqsClamps) {
  // 9.5 is past kRlkitLimits' mean bound (9): its gradient is zero and its action that of a mean of 9.
  check_backward_against_finite_differences(kRlkitLimits, 9.5f);
}

TEST(TanhGaussian, RlkitLimitsClampTheMeanAndTheLogStd) {
  const ActionBox box = make_box({-1.0}, {1.0});
  Matrix out(2, 2), at_bounds(2, 2);
  out << 12.0f, -0.3f, -8.0f, 3.0f;  // column 0: mean 12, log σ −8; column 1: mean −0.3, log σ 3
  at_bounds << 9.0f, -0.3f, -5.0f, 2.0f;
  TanhGaussianDraw d, bounded, sac;
  d.noise = bounded.noise = sac.noise = Matrix::Constant(1, 2, -1.5f);
  evaluate_tanh_gaussian(out, box, &d, kRlkitLimits);
  evaluate_tanh_gaussian(at_bounds, box, &bounded, kRlkitLimits);
  EXPECT_EQ(d.action, bounded.action);
  EXPECT_EQ(d.log_prob, bounded.log_prob);
  EXPECT_FLOAT_EQ(d.std(0), std::exp(-5.0f));
  evaluate_tanh_gaussian(out, box, &sac);  // SAC's clamps: log σ −8 passes, and so does the mean
  EXPECT_FLOAT_EQ(sac.std(0), std::exp(-8.0f));
  EXPECT_NE(sac.log_prob(0), d.log_prob(0));
}

TEST(TanhGaussian, TemperatureGradientMatchesFiniteDifferencesOfItsLoss) {
  Matrix log_prob(1, 5);
  log_prob << -1.0f, 0.5f, 2.0f, -3.0f, 0.1f;
  const float target = -3.0f;
  auto loss = [&](double log_alpha) { return -log_alpha * (log_prob.cast<double>().array() + target).mean(); };
  const double fd = (loss(0.3 + 1e-3) - loss(0.3 - 1e-3)) / 2e-3;
  EXPECT_NEAR(temperature_gradient(log_prob, target), fd, 1e-5);
  // Entropy above target (log π low) pushes log α down: the gradient is positive.
  EXPECT_GT(temperature_gradient(Matrix::Constant(1, 3, -10.0f), -3.0f), 0.0f);
}

TEST(RandomSubset, DrawsDistinctCriticsUniformly) {
  Rng rng(2);
  std::vector<int> pool(10), out;
  std::iota(pool.begin(), pool.end(), 0);
  std::vector<int> counts(10, 0);
  for (int t = 0; t < 20000; ++t) {
    random_subset(2, rng, &pool, &out);
    ASSERT_EQ(out.size(), 2u);
    ASSERT_NE(out[0], out[1]);
    for (int k : out) ++counts[k];
  }
  for (int c : counts) EXPECT_NEAR(c, 4000, 300);
  random_subset(0, rng, &pool, &out);
  EXPECT_TRUE(out.empty());
}

SacConfig small(int critics, int subset, float es_alpha) {
  SacConfig c;
  c.critics = critics;
  c.target_subset = subset;
  c.hidden = {64, 64};
  c.actor_lr = c.critic_lr = 1e-3f;
  c.es.alpha = es_alpha;
  return c;
}

TEST(Sac, LearnsTheBanditAndTunesTemperatureTowardsTheTargetEntropy) {
  Rng data(7);
  Sac agent(2, make_box({-1.0}, {1.0}), small(3, 0, 0.2f), 4);
  const double before = policy_error(agent);
  for (int i = 0; i < 3000; ++i) agent.update(contextual_bandit(data, 128));
  EXPECT_LT(policy_error(agent), 0.1) << "before: " << before;
  // A reward of −d² is best met by a narrow policy; α must have moved from 1 by far.
  EXPECT_LT(agent.alpha(), 0.5f);
}

TEST(SacBc, BcAlphaTradesCloningTheDataAgainstMaximizingQ) {
  // SAC+BC on behaviour_bandit's data, as TD3+BC's test: a tiny α clones the behaviour, 2.5 follows the critics.
  const auto train = [](float bc_alpha) {
    SacConfig c = small(2, 0, 0.2f);
    c.bc_alpha = bc_alpha;
    auto agent = std::make_unique<Sac>(2, make_box({-1.0}, {1.0}), c, 4);
    Rng rng(9);
    for (int step = 0; step < 3000; ++step) agent->update(behaviour_bandit(rng, 128));
    return agent;
  };
  const auto cloner = train(1e-4f), maximizer = train(2.5f);
  EXPECT_LT(policy_error(*cloner, 0.5), 0.08) << "a small bc-alpha did not clone the data's actions";
  EXPECT_LT(policy_error(*maximizer), 0.1) << "bc-alpha 2.5 did not follow the critics";
  EXPECT_LT(policy_error(*cloner, 0.5), policy_error(*maximizer, 0.5));
}

TEST(Sac, RedqConfigurationLearnsWithSubsetTargetsAndDelayedActor) {
  Rng data(8);
  SacConfig c = small(10, 2, 0.0f);
  c.policy_delay = 5;
  Sac agent(2, make_box({-1.0}, {1.0}), c, 5);
  const Vector p0 = agent.policy_params();
  agent.update(contextual_bandit(data, 64));
  EXPECT_EQ(Vector(agent.policy_params()), p0) << "actor moved before its delay";
  EXPECT_EQ(agent.policy_updates(), 0);
  for (int i = 1; i < 5; ++i) agent.update(contextual_bandit(data, 64));
  EXPECT_EQ(agent.policy_updates(), 1);
  EXPECT_NE(Vector(agent.policy_params()), p0) << "actor did not move at its delay";
  for (int i = 5; i < 5000; ++i) agent.update(contextual_bandit(data, 128));
  EXPECT_LT(policy_error(agent), 0.15);
}

void expect_save_load_continues_bit_for_bit(const SacConfig& config) {
  Rng data(9);
  Sac a(2, make_box({-1.0}, {1.0}), config, 1);
  for (int i = 0; i < 3; ++i) a.update(contextual_bandit(data, 32));
  std::stringstream s;
  BinaryWriter w(s);
  a.save(w);
  Sac b(2, make_box({-1.0}, {1.0}), config, 99);
  BinaryReader r(s, "sac");
  b.load(r);
  TransitionBatch batch = contextual_bandit(data, 32);
  batch.terminated.setZero();  // bootstrapped, so the target (REDQ: its subset) shows in the loss
  for (int i = 0; i < 6; ++i) EXPECT_EQ(a.update(batch).critic_loss, b.update(batch).critic_loss) << "update " << i;
  EXPECT_EQ(a.alpha(), b.alpha());
}

TEST(Sac, SaveLoadContinuesBitForBit) { expect_save_load_continues_bit_for_bit(small(2, 0, 0.2f)); }

// REDQ's target subsets after a load must be the ones the saved agent would have drawn.
TEST(Sac, RedqSaveLoadContinuesBitForBit) { expect_save_load_continues_bit_for_bit(small(10, 2, 0.0f)); }

// MCQ's behaviour model is part of the agent: a loaded one samples the same pseudo-targets.
TEST(Sac, McqSaveLoadContinuesBitForBit) {
  SacConfig c = small(2, 0, 0.0f);
  c.mcq.lambda = 0.7f;
  c.vae.hidden = {16};
  expect_save_load_continues_bit_for_bit(c);
}

// CQL's penalty and MCQ's regression both regularize the critics; an agent takes one.
TEST(Sac, RefusesTwoCriticRegularizersAndABadMcqLambda) {
  SacConfig c = small(2, 0, 0.0f);
  c.mcq.lambda = 0.7f;
  c.cql.weight = 5.0f;
  EXPECT_THROW(Sac(2, make_box({-1.0}, {1.0}), c, 0), std::invalid_argument);
  c.cql.weight = 0.0f;
  c.mcq.lambda = 0.0f;
  EXPECT_THROW(Sac(2, make_box({-1.0}, {1.0}), c, 0), std::invalid_argument);
}

TEST(Sac, RefusesABadSubsetSize) {
  EXPECT_THROW(Sac(2, make_box({-1.0}, {1.0}), small(4, 1, 0), 0), std::invalid_argument);
  EXPECT_THROW(Sac(2, make_box({-1.0}, {1.0}), small(4, 5, 0), 0), std::invalid_argument);
}

}  // namespace
}  // namespace es
