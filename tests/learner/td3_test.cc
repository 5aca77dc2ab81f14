#include "learner/td3.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "common/policy.h"
#include "common/rng.h"
#include "tests/learner/bandit.h"

namespace es {
namespace {

using testing::behaviour_bandit;
using testing::contextual_bandit;
using testing::policy_error;
using testing::unit_box;

Td3Config small_config(int critics, float alpha) {
  Td3Config c;
  c.critics = critics;
  c.hidden = {64, 64};
  c.actor_lr = 1e-3f;
  c.critic_lr = 1e-3f;
  c.es.alpha = alpha;
  return c;
}

TEST(Td3, LearnsAContextualBanditWithAnEnsembleAndTheEsPenalty) {
  Rng data_rng(3);
  Td3 agent(2, unit_box(1), small_config(/*critics=*/5, /*alpha=*/0.5f), 11);
  const double before = policy_error(agent);
  UpdateStats last;
  for (int i = 0; i < 3000; ++i) last = agent.update(contextual_bandit(data_rng, 128));
  const double after = policy_error(agent);
  EXPECT_LT(after, 0.1) << "policy did not learn to track s0 (error before " << before << ")";
  EXPECT_LT(after, before / 3);
  EXPECT_LT(last.critic_loss, 5 * 0.01) << "critics did not fit the reward";
  EXPECT_EQ(agent.updates(), 3000);
}

TEST(Td3, PolicyDelayUpdatesTheActorEveryOtherStep) {
  Rng data_rng(4);
  Td3 agent(2, unit_box(1), small_config(2, 0.0f), 1);
  const TransitionBatch batch = contextual_bandit(data_rng, 32);
  const Vector p0 = agent.policy_params();
  const UpdateStats first = agent.update(batch);
  EXPECT_TRUE(std::isnan(first.actor_loss));
  EXPECT_EQ(Vector(agent.policy_params()), p0) << "actor moved on a delayed step";
  const UpdateStats second = agent.update(batch);
  EXPECT_FALSE(std::isnan(second.actor_loss));
  EXPECT_NE(Vector(agent.policy_params()), p0);
}

// es-train's actor copies the weights only when policy_updates() moves: it must move exactly when they do.
TEST(Td3, PolicyUpdatesCountExactlyTheStepsThatMoveTheActor) {
  Rng data_rng(4);
  Td3 agent(2, unit_box(1), small_config(2, 0.0f), 1);
  Vector before = agent.policy_params();
  EXPECT_EQ(agent.policy_updates(), 0);
  for (int i = 1; i <= 6; ++i) {
    const int64_t counted = agent.policy_updates();
    agent.update(contextual_bandit(data_rng, 32));
    const bool moved = Vector(agent.policy_params()) != before;
    EXPECT_EQ(agent.policy_updates() != counted, moved) << "update " << i;
    EXPECT_EQ(agent.policy_updates(), i / 2) << "update " << i;
    before = agent.policy_params();
  }
}

TEST(Td3, ReportsEnsembleDisagreementOfTheTargetCritics) {
  Rng data_rng(5);
  Td3 agent(2, unit_box(1), small_config(4, 0.2f), 2);
  const UpdateStats s = agent.update(contextual_bandit(data_rng, 64));
  // Freshly initialized, independent critics disagree; the number must be a real, positive std.
  EXPECT_GT(s.ensemble_std, 0.0f);
  EXPECT_TRUE(std::isfinite(s.q_mean));
}

TEST(Td3, SaveLoadContinuesBitForBit) {
  Rng data_rng(6);
  Td3 a(2, unit_box(1), small_config(3, 0.2f), 9);
  for (int i = 0; i < 5; ++i) a.update(contextual_bandit(data_rng, 32));
  std::stringstream s;
  BinaryWriter w(s);
  a.save(w);
  Td3 b(2, unit_box(1), small_config(3, 0.2f), 12345);  // another seed: everything must come from the file
  BinaryReader r(s, "td3");
  b.load(r);
  const TransitionBatch batch = contextual_bandit(data_rng, 32);
  for (int i = 0; i < 4; ++i) {
    const UpdateStats sa = a.update(batch), sb = b.update(batch);
    EXPECT_EQ(sa.critic_loss, sb.critic_loss);
  }
  EXPECT_EQ(Vector(a.policy_params()), Vector(b.policy_params()));
}

TEST(Td3, LoadRefusesAnotherEnsembleSize) {
  Td3 a(2, unit_box(1), small_config(3, 0.2f), 9);
  std::stringstream s;
  BinaryWriter w(s);
  a.save(w);
  Td3 b(2, unit_box(1), small_config(2, 0.2f), 9);
  BinaryReader r(s, "ckpt");
  EXPECT_THROW(b.load(r), std::runtime_error);
}

// TD3+BC's actor loss at θ, computed outside the agent from its critics and a Policy: −λ·mean_j Q̄(s_j, π_θ(s_j))
// + mean_{j,i} (π_θ(s_j)_i − a_ji)², with Q̄ the mean of the critics and λ given (held fixed, as the agent does).
// With lambda_out, λ = bc_alpha / mean_j |Q̄| at θ is written there instead, and the loss uses it.
double td3_bc_loss(const Td3& agent, const ActionBox& box, const TransitionBatch& b, const Vector& theta,
                   double bc_alpha, double* lambda) {
  Policy policy(agent.policy_spec(), box);
  policy.set_params({theta.data(), static_cast<size_t>(theta.size())});
  const int obs_dim = b.obs_dim(), act_dim = b.act_dim();
  Matrix input(obs_dim + act_dim, b.size());
  double bc = 0.0;
  std::vector<double> obs(obs_dim), act(act_dim);
  for (Eigen::Index j = 0; j < b.size(); ++j) {
    for (int i = 0; i < obs_dim; ++i) obs[i] = b.obs(i, j);
    policy.act(obs, act);
    for (int i = 0; i < obs_dim; ++i) input(i, j) = b.obs(i, j);
    for (int i = 0; i < act_dim; ++i) {
      input(obs_dim + i, j) = static_cast<float>(act[i]);
      bc += (act[i] - b.action(i, j)) * (act[i] - b.action(i, j));
    }
  }
  Eigen::VectorXd q_bar = Eigen::VectorXd::Zero(b.size());
  for (int k = 0; k < agent.critics().size(); ++k) {
    nn::Mlp critic = agent.critics().critic(k);
    q_bar += critic.forward(input).row(0).transpose().cast<double>() / agent.critics().size();
  }
  if (*lambda == 0.0) *lambda = bc_alpha / q_bar.cwiseAbs().mean();
  return -*lambda * q_bar.mean() + bc / static_cast<double>(b.size() * act_dim);
}

TEST(Td3Bc, ActorGradientIsTheFiniteDifferenceOfItsLoss) {
  // An asymmetric box, so the half-range scaling of both terms is exercised; 3 critics, the actor on their mean.
  const std::vector<double> lo{-0.4, -2.0}, hi{0.4, 1.0};
  const ActionBox box(lo, hi);
  Td3Config c = small_config(3, 0.3f);
  c.hidden = {16, 16};
  c.policy_delay = 1;
  c.bc_alpha = 2.5f;
  Td3 agent(3, box, c, 21);
  Rng rng(8);
  TransitionBatch b;
  b.resize(3, 2, 24);
  for (Eigen::Index j = 0; j < b.size(); ++j) {
    for (int i = 0; i < 3; ++i) b.obs(i, j) = b.next_obs(i, j) = static_cast<float>(rng.uniform(-1, 1));
    for (int i = 0; i < 2; ++i) b.action(i, j) = static_cast<float>(rng.uniform(lo[i], hi[i]));
    b.reward(j) = static_cast<float>(rng.uniform(-1, 1));
    b.terminated(j) = b.truncated(j) = 0.0f;
  }
  const Vector theta0 = agent.policy_params();
  const UpdateStats stats = agent.update(b);
  const Vector grad = agent.actor().grads();
  double lambda = 0.0;  // set at θ0, then held
  const double loss0 = td3_bc_loss(agent, box, b, theta0, c.bc_alpha, &lambda);
  EXPECT_NEAR(stats.actor_loss, loss0, 1e-4 * std::max(1.0, std::abs(loss0)));
  double bc_only_lambda = 1e-12;  // ~no Q term: the behaviour-cloning part of the gradient alone
  int checked = 0, bc_differs = 0;
  for (Eigen::Index p = 0; p < theta0.size(); p += 7) {
    const double h = 1e-3;
    Vector up = theta0, down = theta0;
    up(p) += static_cast<float>(h);
    down(p) -= static_cast<float>(h);
    const double fd = (td3_bc_loss(agent, box, b, up, c.bc_alpha, &lambda) -
                       td3_bc_loss(agent, box, b, down, c.bc_alpha, &lambda)) / (2 * h);
    EXPECT_NEAR(grad(p), fd, 2e-3 + 2e-2 * std::abs(fd)) << "parameter " << p;
    const double bc_fd = (td3_bc_loss(agent, box, b, up, c.bc_alpha, &bc_only_lambda) -
                          td3_bc_loss(agent, box, b, down, c.bc_alpha, &bc_only_lambda)) / (2 * h);
    bc_differs += std::abs(bc_fd - fd) > 1e-2 + 5e-2 * std::abs(fd);
    ++checked;
  }
  EXPECT_GT(checked, 50);
  EXPECT_GT(bc_differs, checked / 4) << "the Q term hardly moves the gradient: the check would miss a wrong λ";
}

TEST(Td3Bc, BcAlphaTradesCloningTheDataAgainstMaximizingQ) {
  // On behaviour_bandit's data a tiny α must clone the behaviour (π(s) ≈ 0.5·s₀); TD3+BC's 2.5 must follow the
  // critics to the reward's peak at s₀ (λ divides by mean|Q|, small here, so the Q term weighs in fully).
  const auto train = [](float bc_alpha) {
    Td3Config c = small_config(2, 0.2f);
    c.bc_alpha = bc_alpha;
    auto agent = std::make_unique<Td3>(2, unit_box(1), c, 4);
    Rng rng(9);
    for (int step = 0; step < 2500; ++step) agent->update(behaviour_bandit(rng, 128));
    return agent;
  };
  const auto cloner = train(1e-4f), maximizer = train(2.5f);
  EXPECT_LT(policy_error(*cloner, 0.5), 0.06) << "a small bc-alpha did not clone the data's actions";
  EXPECT_LT(policy_error(*maximizer), 0.1) << "bc-alpha 2.5 did not follow the critics";
  EXPECT_LT(policy_error(*cloner, 0.5), policy_error(*maximizer, 0.5));
}

TEST(Td3, RefusesFewerThanTwoCritics) {
  EXPECT_THROW(Td3(2, unit_box(1), small_config(1, 0.0f), 0), std::invalid_argument);
}

}  // namespace
}  // namespace es
