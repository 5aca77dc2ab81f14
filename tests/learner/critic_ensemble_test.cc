#include "learner/critic_ensemble.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/nn/thread_pool.h"
#include "common/rng.h"
#include "learner/conservative_penalty.h"
#include "tests/learner/double_mlp.h"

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

TEST(CriticEnsemble, MinActionGradientGoesThroughEachColumnsLowestCritic) {
  Rng rng(7);
  CriticEnsemble critics(3, 2, 3, {16, 16}, 1e-3f, rng);
  Matrix obs(3, 8), action(2, 8), sa(5, 8);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = static_cast<float>(rng.normal());
  for (Eigen::Index i = 0; i < action.size(); ++i) action.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  const auto min_q = [&](const Matrix& a) {  // per column, in double
    sa << obs, a;
    Eigen::MatrixXd q(3, 8);
    for (int k = 0; k < 3; ++k) q.row(k) = testing::forward_double(critics.critic(k).spec(),
                                                                  critics.critic(k).params(), sa.cast<double>());
    return Eigen::RowVectorXd(q.colwise().minCoeff());
  };
  Matrix grad;
  const float value = critics.min_q_action_gradient(obs, action, &grad);
  EXPECT_NEAR(value, min_q(action).mean(), 1e-5);
  for (Eigen::Index i = 0; i < action.size(); ++i) {
    Matrix up = action, down = action;
    up.data()[i] += 1e-4f;
    down.data()[i] -= 1e-4f;
    const Eigen::Index j = i / 2;
    const double fd = (min_q(up)(j) - min_q(down)(j)) / (double{up.data()[i]} - down.data()[i]);
    EXPECT_NEAR(grad.data()[i], fd, 1e-3 + 1e-2 * std::abs(fd)) << "entry " << i;
  }
  // Not the mean's: the critics disagree, so the two gradients differ.
  Matrix mean_grad;
  critics.mean_q_action_gradient(obs, action, &mean_grad);
  EXPECT_GT((grad - mean_grad).cwiseAbs().maxCoeff(), 1e-3);
}

// Critic `spec` at parameters theta: MSE(Q(s, a), y) + w · mean_j [log Σ_n exp(Q(s_j, a_nj) − log μ_nj) − Q(s_j, a_j)],
// in double, from forward passes alone.
double conservative_loss(const nn::MlpSpec& spec, const Vector& theta, const Matrix& obs, const Matrix& action,
                         const Matrix& y, const ConservativePenalty& p, double weight) {
  const Eigen::Index b = obs.cols(), s = p.actions.cols() / b;
  Eigen::MatrixXd sa(obs.rows() + action.rows(), b);
  sa << obs.cast<double>(), action.cast<double>();
  const Eigen::MatrixXd q_data = testing::forward_double(spec, theta, sa);
  double mse = 0.0, penalty = 0.0;
  for (Eigen::Index j = 0; j < b; ++j) mse += std::pow(q_data(0, j) - y(0, j), 2) / b;
  std::vector<double> sums(static_cast<size_t>(b), 0.0);
  for (Eigen::Index n = 0; n < s; ++n) {
    sa.bottomRows(action.rows()) = p.actions.middleCols(n * b, b).cast<double>();
    const Eigen::MatrixXd q = testing::forward_double(spec, theta, sa);
    for (Eigen::Index j = 0; j < b; ++j) sums[j] += std::exp(q(0, j) - p.log_density(0, n * b + j));
  }
  for (Eigen::Index j = 0; j < b; ++j) penalty += (std::log(sums[j]) - q_data(0, j)) / b;
  return mse + weight * penalty;
}

TEST(CriticEnsemble, ConservativeRegressionGradientIsTheFiniteDifferenceOfItsLoss) {
  Rng rng(5);
  nn::ThreadPool pool(2);
  CriticEnsemble critics(3, 2, 3, {16, 16}, 1e-3f, rng,
                         &pool);  // 2 critics whole on a thread, 1 shared  // 2 critics whole on a thread, 1 shared
  const int b = 6, s = 4;
  Matrix obs(3, b), action(2, b), y(1, b);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = static_cast<float>(rng.normal());
  for (Eigen::Index i = 0; i < action.size(); ++i) action.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] = static_cast<float>(rng.normal());
  const double weight = 3.0;
  ConservativePenalty p;
  p.weight = static_cast<float>(weight);
  p.states = obs.replicate(1, s);
  p.actions.resize(2, s * b);
  p.log_density.resize(1, s * b);
  for (Eigen::Index i = 0; i < p.actions.size(); ++i) p.actions.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  for (Eigen::Index i = 0; i < p.log_density.size(); ++i) p.log_density.data()[i] = static_cast<float>(rng.normal());
  std::vector<Vector> theta;
  for (int k = 0; k < critics.size(); ++k) theta.push_back(critics.critic(k).params());
  float q_mean = 0.0f;
  const float loss = critics.regress(obs, action, y, &q_mean, &p);
  double expected_loss = 0.0, expected_q = 0.0;
  for (int k = 0; k < critics.size(); ++k) {
    expected_loss += conservative_loss(critics.critic(k).spec(), theta[k], obs, action, y, p, weight);
    nn::Mlp net = critics.critic(k);
    net.params() = theta[k];
    Matrix sa(5, b);
    sa << obs, action;
    expected_q += net.forward(sa).sum() / (3.0 * b);
  }
  EXPECT_NEAR(loss, expected_loss, 1e-4 * std::abs(expected_loss));
  EXPECT_NEAR(q_mean, expected_q, 1e-5) << "q_mean must average the data's values only";
  for (int k = 0; k < critics.size(); ++k) {
    const auto grads = critics.critic(k).grads();
    EXPECT_NE(critics.critic(k).params(), theta[k]) << "critic " << k << " took no step";
    int checked = 0;
    for (Eigen::Index i = 0; i < theta[k].size(); i += 3) {
      const double h = 1e-5;
      const auto& spec = critics.critic(k).spec();
      // The parameters are floats: divide by the step they actually took.
      Vector up_f = theta[k], down_f = theta[k];
      up_f[i] += static_cast<float>(h);
      down_f[i] -= static_cast<float>(h);
      const double step = double{up_f[i]} - down_f[i];
      const double fd = (conservative_loss(spec, up_f, obs, action, y, p, weight) -
                         conservative_loss(spec, down_f, obs, action, y, p, weight)) / step;
      EXPECT_NEAR(grads[i], fd, 1e-3 + 1e-2 * std::abs(fd)) << "critic " << k << ", parameter " << i;
      ++checked;
    }
    EXPECT_GT(checked, 100);
  }
}

TEST(CriticEnsemble, ConservativeRegressionAtWeightZeroIsThePlainOneAndRefusesColumnsThatDoNotFit) {
  Rng a(6), b(6);
  CriticEnsemble plain(3, 2, 2, {8}, 1e-3f, a), wide(3, 2, 2, {8}, 1e-3f, b);
  Matrix obs(3, 4), action(2, 4), y(1, 4);
  for (Eigen::Index i = 0; i < obs.size(); ++i) obs.data()[i] = static_cast<float>(a.normal());
  for (Eigen::Index i = 0; i < action.size(); ++i) action.data()[i] = static_cast<float>(a.uniform(-1, 1));
  for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] = static_cast<float>(a.normal());
  ConservativePenalty p;  // weight 0
  p.states = obs.replicate(1, 2);
  p.actions = Matrix::Constant(2, 8, 0.5f);
  p.log_density = Matrix::Zero(1, 8);
  float q_plain = 0.0f, q_wide = 0.0f;
  for (int step = 0; step < 3; ++step) {
    const float l_plain = plain.regress(obs, action, y, &q_plain);
    const float l_wide = wide.regress(obs, action, y, &q_wide, &p);
    EXPECT_NEAR(l_wide, l_plain, 1e-6f * std::abs(l_plain)) << "step " << step;
    EXPECT_NEAR(q_wide, q_plain, 1e-6f) << "step " << step;
  }
  for (int k = 0; k < 2; ++k) EXPECT_TRUE(wide.critic(k).params().isApprox(plain.critic(k).params(), 1e-6f));
  ConservativePenalty odd = p;
  odd.states = Matrix::Zero(2, 8);  // the states of another task
  EXPECT_THROW(plain.regress(obs, action, y, &q_plain, &odd), std::invalid_argument);
  odd.states = obs.replicate(1, 2);
  odd.actions = Matrix::Zero(2, 7);
  EXPECT_THROW(plain.regress(obs, action, y, &q_plain, &odd), std::invalid_argument) << "7 actions for 8 states";
}

}  // namespace
}  // namespace es
