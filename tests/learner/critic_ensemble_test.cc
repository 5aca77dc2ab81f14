#include "learner/critic_ensemble.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/nn/thread_pool.h"
#include "common/rng.h"

namespace es {
namespace {

TEST(CriticEnsemble, SubsetTargetIsTheMinimumOverTheChosenTargetCriticsByHand) {
  Rng rng(1);
  CriticEnsemble critics(2, 1, 4, {8}, 1e-3f, rng);
  Matrix next_obs(2, 3), next_action(1, 3);
  next_obs << 0.1f, -0.2f, 0.3f, 0.5f, 0.0f, -0.7f;
  next_action << 0.2f, -0.9f, 0.4f;
  Matrix sa(3, 3);
  sa << next_obs, next_action;
  Matrix q(4, 3);
  for (int k = 0; k < 4; ++k) {
    nn::Mlp t = critics.target(k);
    q.row(k) = t.forward(sa);
  }
  const std::vector<int> subset = {3, 1};
  Matrix v;
  const float disagreement = critics.next_value(next_obs, next_action, {.alpha = 0.0f}, subset, true, &v);
  for (int j = 0; j < 3; ++j) EXPECT_FLOAT_EQ(v(j), std::min(q(3, j), q(1, j))) << "sample " << j;
  // The reported disagreement is over all four critics, not the subset.
  Matrix all;
  EXPECT_FLOAT_EQ(critics.next_value(next_obs, next_action, {.alpha = 0.0f}, {}, true, &all), disagreement);
  for (int j = 0; j < 3; ++j) EXPECT_FLOAT_EQ(all(j), q.col(j).minCoeff());
  // Without the disagreement only the subset runs: the same target, to the bit, and no disagreement.
  Matrix lean;
  EXPECT_TRUE(std::isnan(critics.next_value(next_obs, next_action, {.alpha = 0.0f}, subset, false, &lean)));
  EXPECT_EQ(lean, v);
}

// The subset's critics run whole on the pool's threads, or share their layers, as the full ensemble's do: the
// target is the same at any thread count.
TEST(CriticEnsemble, SubsetTargetIsTheSameOnAnyThreadCount) {
  Rng data(3);
  Matrix next_obs(5, 64), next_action(2, 64);
  for (Eigen::Index i = 0; i < next_obs.size(); ++i) next_obs.data()[i] = static_cast<float>(data.normal());
  for (Eigen::Index i = 0; i < next_action.size(); ++i) next_action.data()[i] = static_cast<float>(data.normal());
  Matrix one_thread;
  for (const int threads : {1, 2, 3}) {
    nn::ThreadPool pool(threads);
    Rng init(7);
    CriticEnsemble critics(5, 2, 5, {16, 16}, 1e-3f, init, &pool);
    for (const std::vector<int>& subset : {std::vector<int>{4, 0}, std::vector<int>{1, 3}, std::vector<int>{2, 4}}) {
      Matrix lean, full;
      critics.next_value(next_obs, next_action, {.alpha = 0.3f}, subset, false, &lean);
      critics.next_value(next_obs, next_action, {.alpha = 0.3f}, subset, true, &full);
      EXPECT_EQ(lean, full) << threads << " threads, subset " << subset[0] << "," << subset[1];
      if (subset[0] != 4) continue;
      if (threads == 1) one_thread = lean;
      EXPECT_EQ(lean, one_thread) << threads << " threads";
    }
  }
}

// mean over the first n critics of Q_k(s, a), summed over the batch, in double for the differences.
double mean_q_sum(const CriticEnsemble& critics, int n, const Matrix& obs, const Matrix& action) {
  Matrix sa(obs.rows() + action.rows(), obs.cols());
  sa << obs, action;
  double total = 0.0;
  for (int k = 0; k < n; ++k) {
    nn::Mlp q = critics.critic(k);
    total += q.forward(sa).cast<double>().sum();
  }
  return total / n;
}

TEST(CriticEnsemble, ActionGradientOfTheFirstNCriticsMatchesFiniteDifferences) {
  Rng rng(2);
  CriticEnsemble critics(3, 2, 4, {16, 16}, 1e-3f, rng);
  Matrix obs(3, 5), action(2, 5);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = static_cast<float>(rng.normal());
  for (Eigen::Index i = 0; i < action.size(); ++i) action.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  for (int n : {1, 2, 4}) {
    Matrix grad;
    const float q_mean = critics.mean_q_action_gradient(obs, action, &grad, n);
    EXPECT_NEAR(q_mean, mean_q_sum(critics, n, obs, action) / 5, 1e-5) << n << " critics";
    ASSERT_EQ(grad.rows(), 2);
    ASSERT_EQ(grad.cols(), 5);
    const double h = 1e-3;  // small, so that no ReLU of 16-wide layers changes side
    for (Eigen::Index i = 0; i < action.size(); ++i) {
      Matrix up = action, down = action;
      up.data()[i] += static_cast<float>(h);
      down.data()[i] -= static_cast<float>(h);
      const double numeric = (mean_q_sum(critics, n, obs, up) - mean_q_sum(critics, n, obs, down)) / (2 * h);
      EXPECT_NEAR(grad.data()[i], numeric, 2e-3 + 1e-2 * std::abs(numeric)) << n << " critics, entry " << i;
    }
  }
  // 0 means all of them.
  Matrix all, four;
  critics.mean_q_action_gradient(obs, action, &all, 0);
  critics.mean_q_action_gradient(obs, action, &four, 4);
  EXPECT_EQ(all, four);
  Matrix ignored;
  EXPECT_THROW(critics.mean_q_action_gradient(obs, action, &ignored, 5), std::invalid_argument);
}

}  // namespace
}  // namespace es
