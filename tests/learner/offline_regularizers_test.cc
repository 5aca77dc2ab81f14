// The offline critic regularizers inside the agents, on data that covers a narrow band of actions. CQL(H)'s
// penalty (TD3+BC's and SAC+BC's critics) must leave the critics' values at the data near the rewards and push the
// values of the actions the data never took far below theirs, where plain regression extrapolates. MCQ's OOD
// regression must pull the values at the policy's own actions to the behaviour's best value at their state.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "common/policy.h"
#include "common/rng.h"
#include "learner/sac.h"
#include "learner/td3.h"
#include "tests/learner/bandit.h"

namespace es {
namespace {

using testing::unit_box;

// The contextual bandit (reward −(a − s₀)², terminal) with a narrow behaviour: a = 0.5·s₀ + N(0, 0.05²).
TransitionBatch narrow_bandit(Rng& rng, int n) {
  TransitionBatch b = testing::contextual_bandit(rng, n);
  for (int j = 0; j < n; ++j) {
    b.action(0, j) = std::clamp(0.5f * b.obs(0, j) + 0.05f * static_cast<float>(rng.normal()), -1.0f, 1.0f);
    const float d = b.action(0, j) - b.obs(0, j);
    b.reward(j) = -d * d;
  }
  return b;
}

struct ValueGaps {
  double at_data = 0;  // mean Q − r at the behaviour's actions
  double off_data = 0;  // mean Q − r at actions 0.4 or more from them
};

// Critic 0's error against the true one-step value −(a − s₀)² over a grid of states and actions.
ValueGaps value_gaps(const CriticEnsemble& critics) {
  nn::Mlp q = critics.critic(0);
  ValueGaps g;
  int on = 0, off = 0;
  Matrix sa(3, 1);
  for (int i = 0; i <= 16; ++i) {
    const float s0 = -0.8f + 0.1f * static_cast<float>(i);
    for (int k = 0; k <= 20; ++k) {
      const float a = -1.0f + 0.1f * static_cast<float>(k);
      sa << s0, 0.3f, a;
      const double err = q.forward(sa)(0, 0) + (a - s0) * (a - s0);
      if (std::abs(a - 0.5f * s0) < 0.06f) g.at_data += err, ++on;
      if (std::abs(a - 0.5f * s0) >= 0.4f) g.off_data += err, ++off;
    }
  }
  g.at_data /= on;
  g.off_data /= off;
  return g;
}

template <typename AgentT, typename Config>
ValueGaps train(Config c, float cql_weight) {
  c.hidden = {64, 64};
  c.actor_lr = 1e-3f;
  c.critic_lr = 1e-3f;
  c.bc_alpha = 2.5f;
  c.cql.weight = cql_weight;
  AgentT agent(2, unit_box(1), c, 3);
  Rng rng(8);
  for (int step = 0; step < 500; ++step) agent.update(narrow_bandit(rng, 64));
  return value_gaps(agent.critics());
}

// Measured at 500 steps: plain regression extrapolates 0.8 above the true value off the data, weight 5 puts it
// 12–16 below; both stay within 0.1 of the rewards on the data.
void expect_conservative(const ValueGaps& plain, const ValueGaps& cql) {
  EXPECT_LT(std::abs(plain.at_data), 0.3) << "plain regression did not fit the data";
  EXPECT_LT(std::abs(cql.at_data), 0.3) << "the penalty moved the values on the data";
  EXPECT_GT(plain.off_data, -1.0) << "plain regression was conservative by itself: the check would prove nothing";
  EXPECT_LT(cql.off_data, -5.0) << "the penalty did not push down the actions the data never took";
}

TEST(Cql, Td3BcCriticsAreConservativeOffTheData) {
  const ValueGaps plain = train<Td3>(Td3Config{}, 0.0f), cql = train<Td3>(Td3Config{}, 5.0f);
  expect_conservative(plain, cql);
}

TEST(Cql, SacBcCriticsAreConservativeOffTheData) {
  const ValueGaps plain = train<Sac>(SacConfig{}, 0.0f), cql = train<Sac>(SacConfig{}, 5.0f);
  expect_conservative(plain, cql);
}

// Mean over a grid of states of |Q̄(s, π(s)) − y'(s)|, y'(s) = min_k max Q_k(s, a) over the behaviour's band of
// actions 0.5·s₀ ± 0.1: how far the critics' value at the agent's own action is from the behaviour's best value.
double distance_to_behaviour_best(const Sac& agent) {
  Policy policy(agent.policy_spec(), unit_box(1));
  const auto p = agent.policy_params();
  policy.set_params({p.data(), static_cast<size_t>(p.size())});
  std::vector<double> obs(2), act(1);
  Matrix sa(3, 1);
  double total = 0.0;
  for (int i = 0; i <= 16; ++i) {
    obs = {-0.8 + 0.1 * i, 0.3};
    policy.act(obs, act);
    double best = 1e9, at_policy = 0.0;
    for (int k = 0; k < agent.critics().size(); ++k) {
      nn::Mlp q = agent.critics().critic(k);
      double top = -1e9;
      for (int d = -5; d <= 5; ++d) {
        sa << static_cast<float>(obs[0]), 0.3f, static_cast<float>(0.5 * obs[0] + 0.02 * d);
        top = std::max(top, double{q.forward(sa)(0, 0)});
      }
      best = std::min(best, top);
      sa << static_cast<float>(obs[0]), 0.3f, static_cast<float>(act[0]);
      at_policy += q.forward(sa)(0, 0) / agent.critics().size();
    }
    total += std::abs(at_policy - best) / 17;
  }
  return total;
}

TEST(Mcq, PullsTheValueAtThePolicysActionsToTheBehavioursBest) {
  // Measured at 500 steps: 0.084 with no OOD term (λ 1), 0.028 at MCQ's 0.7, 0.006 at 0.3.
  const auto distance = [](float lambda) {
    SacConfig c;
    c.hidden = {64, 64};
    c.actor_lr = 1e-3f;
    c.critic_lr = 1e-3f;
    c.mcq.lambda = lambda;
    c.vae.hidden = {64, 64};
    Sac agent(2, unit_box(1), c, 3);
    Rng rng(8);
    for (int step = 0; step < 500; ++step) agent.update(narrow_bandit(rng, 64));
    return distance_to_behaviour_best(agent);
  };
  const double plain = distance(1.0f), mcq = distance(0.3f);
  EXPECT_GT(plain, 0.05) << "plain SAC's values already sat at the behaviour's best: the check would prove nothing";
  EXPECT_LT(mcq, 0.02) << "the OOD regression did not pull the policy's values to the pseudo-targets";
}

}  // namespace
}  // namespace es
