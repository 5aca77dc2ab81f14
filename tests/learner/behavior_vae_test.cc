#include "learner/behavior_vae.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/rng.h"
#include "tests/learner/double_mlp.h"

namespace es {
namespace {

using testing::forward_double;

ActionBox box_of(std::vector<double> lo, std::vector<double> hi) { return ActionBox(lo, hi); }

// L = mean_j [Σ_i (â − a)² + KL] at encoder parameters te and decoder parameters td with ε fixed, in double.
double vae_loss(const BehaviorVae& vae, const ActionBox& box, const Vector& te, const Vector& td, const Matrix& obs,
                const Matrix& action, const Matrix& noise) {
  const Eigen::Index b = obs.cols(), s = obs.rows(), z = vae.latent_dim();
  Eigen::MatrixXd sa(s + action.rows(), b);
  sa << obs.cast<double>(), action.cast<double>();
  const Eigen::MatrixXd enc = forward_double(vae.encoder().spec(), te, sa);
  const Eigen::ArrayXXd mu = enc.topRows(z), log_std = enc.bottomRows(z).array().max(-4.0).min(15.0);
  const Eigen::ArrayXXd sigma = log_std.exp();
  const double kl = ((mu.square() + sigma.square() - 1.0) * 0.5 - log_std).sum() / b;
  Eigen::MatrixXd sz(s + z, b);
  sz << obs.cast<double>(), (mu + sigma * noise.cast<double>().array()).matrix();
  const Eigen::ArrayXXd t = forward_double(vae.decoder().spec(), td, sz).array();
  const Eigen::ArrayXXd a_hat = (t.colwise() * box.half_range.cast<double>().array()).colwise() +
                                box.mid.cast<double>().array();
  return (a_hat - action.cast<double>().array()).square().sum() / b + kl;
}

TEST(BehaviorVae, GradientsAreTheFiniteDifferencesOfItsLoss) {
  const ActionBox box = box_of({-1, 0}, {1, 2});  // an asymmetric box: mid and half_range both matter
  Rng rng(3);
  BehaviorVae vae(3, box, {.hidden = {16, 16}}, rng);
  EXPECT_EQ(vae.latent_dim(), 4);
  const int b = 6;
  Matrix obs(3, b), action(2, b), noise(4, b);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = static_cast<float>(rng.normal());
  for (Eigen::Index j = 0; j < b; ++j) {
    action(0, j) = static_cast<float>(rng.uniform(-1, 1));
    action(1, j) = static_cast<float>(rng.uniform(0, 2));
  }
  for (Eigen::Index i = 0; i < noise.size(); ++i) noise.data()[i] = static_cast<float>(rng.normal());
  const Vector te = vae.encoder().params(), td = vae.decoder().params();
  const float loss = vae.train_step_with_noise(obs, action, noise);
  EXPECT_NEAR(loss, vae_loss(vae, box, te, td, obs, action, noise), 1e-4 * std::abs(loss));
  EXPECT_NE(vae.encoder().params(), te) << "no step";
  const auto check = [&](bool encoder) {
    const auto grads = encoder ? vae.encoder().grads() : vae.decoder().grads();
    const Vector& theta = encoder ? te : td;
    int checked = 0;
    for (Eigen::Index i = 0; i < theta.size(); i += 2) {
      Vector up = theta, down = theta;
      up[i] += 1e-5f;
      down[i] -= 1e-5f;
      const double step = double{up[i]} - down[i];
      const double fd = encoder ? (vae_loss(vae, box, up, td, obs, action, noise) -
                                   vae_loss(vae, box, down, td, obs, action, noise)) / step
                                : (vae_loss(vae, box, te, up, obs, action, noise) -
                                   vae_loss(vae, box, te, down, obs, action, noise)) / step;
      EXPECT_NEAR(grads[i], fd, 1e-3 + 1e-2 * std::abs(fd)) << (encoder ? "encoder" : "decoder") << " param " << i;
      ++checked;
    }
    EXPECT_GT(checked, 100);
  };
  check(true);
  check(false);
}

TEST(BehaviorVae, LearnsTheBehaviourAndSamplesEachStatesOwn) {
  // The behaviour acts a = 0.5·s₀ + N(0, 0.05²): the decoded samples of each state must land near its own 0.5·s₀.
  const ActionBox box = box_of({-1}, {1});
  Rng rng(5);
  BehaviorVae vae(2, box, {.hidden = {64, 64}}, rng);
  const int b = 128;
  Matrix obs(2, b), action(1, b);
  for (int step = 0; step < 1500; ++step) {
    for (int j = 0; j < b; ++j) {
      obs(0, j) = static_cast<float>(rng.uniform(-1, 1));
      obs(1, j) = static_cast<float>(rng.uniform(-1, 1));
      action(0, j) = std::clamp(0.5f * obs(0, j) + 0.05f * static_cast<float>(rng.normal()), -1.0f, 1.0f);
    }
    vae.train_step(obs, action, rng);
  }
  for (int j = 0; j < b; ++j) obs(0, j) = -0.9f + 1.8f * static_cast<float>(j) / (b - 1);
  Matrix samples;
  vae.sample(obs, 5, rng, &samples);
  ASSERT_EQ(samples.rows(), 1);
  ASSERT_EQ(samples.cols(), 5 * b);
  double err = 0.0;
  for (int d = 0; d < 5; ++d)
    for (int j = 0; j < b; ++j) {
      ASSERT_LE(std::abs(samples(0, d * b + j)), 1.0f);
      err += std::abs(samples(0, d * b + j) - 0.5 * obs(0, j)) / (5.0 * b);
    }
  EXPECT_LT(err, 0.08) << "samples far from the behaviour 0.5·s₀";
}

TEST(BehaviorVae, SaveLoadContinuesTheSameModel) {
  const ActionBox box = box_of({-1, -1}, {1, 1});
  Rng a(1), b(1);
  BehaviorVae vae(3, box, {.hidden = {8}}, a), other(3, box, {.hidden = {8}}, b);
  Matrix obs = Matrix::Constant(3, 4, 0.2f), action = Matrix::Constant(2, 4, 0.5f);
  Rng noise(2);
  vae.train_step(obs, action, noise);
  std::stringstream s;
  {
    BinaryWriter w(s);
    vae.save(w);
  }
  BinaryReader r(s, "vae");
  other.load(r);
  Rng n1(7), n2(7);
  EXPECT_EQ(vae.train_step(obs, action, n1), other.train_step(obs, action, n2)) << "the Adam moments differ";
  EXPECT_EQ(vae.decoder().params(), other.decoder().params());
  BehaviorVae wider(3, box, {.hidden = {9}}, a);
  std::stringstream t;
  {
    BinaryWriter w(t);
    vae.save(w);
  }
  BinaryReader r2(t, "vae");
  EXPECT_THROW(wider.load(r2), std::exception);
}

}  // namespace
}  // namespace es
