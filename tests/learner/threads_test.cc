// The learner's threads share each update's work (whole critics, and the rows or columns of every layer's
// products) so that training gives the same bits for any number of threads: a seed means one run.

#include <gtest/gtest.h>

#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/rng.h"
#include "learner/sac.h"
#include "learner/td3.h"

namespace es {
namespace {

// Dimensions off every packet and register-tile multiple, so that edge tiles and partial packets are exercised.
constexpr int kObs = 11, kAct = 3, kBatch = 100;
const std::vector<int> kHidden = {70, 37};

TransitionBatch random_batch(Rng& rng) {
  TransitionBatch b;
  b.resize(kObs, kAct, kBatch);
  for (Matrix* m : {&b.obs, &b.next_obs, &b.action, &b.reward}) {
    for (Eigen::Index i = 0; i < m->size(); ++i) m->data()[i] = static_cast<float>(rng.uniform(-1, 1));
  }
  for (Eigen::Index j = 0; j < kBatch; ++j) {
    b.terminated(j) = rng.uniform(0, 1) < 0.1 ? 1.0f : 0.0f;
    b.truncated(j) = 0.0f;
  }
  return b;
}

ActionBox box() {
  const std::vector<double> lo(kAct, -2.0), hi(kAct, 1.0);
  return ActionBox(lo, hi);
}

// Every update's statistics and the final checkpoint (networks, targets, optimizer moments, random streams).
std::string train(Agent& agent) {
  Rng data(7);
  std::stringstream out;
  for (int i = 0; i < 6; ++i) {
    const UpdateStats s = agent.update(random_batch(data));
    out << s.critic_loss << ' ' << s.actor_loss << ' ' << s.q_mean << ' ' << s.ensemble_std << '\n';
  }
  BinaryWriter w(out);
  agent.save(w);
  return out.str();
}

std::string td3(int critics, int threads) {
  Td3Config c;
  c.critics = critics;
  c.hidden = kHidden;
  c.threads = threads;
  Td3 agent(kObs, box(), c, 3);
  return train(agent);
}

std::string sac(int critics, int subset, int threads) {
  SacConfig c;
  c.critics = critics;
  c.hidden = kHidden;
  c.target_subset = subset;
  c.policy_delay = subset > 0 ? 3 : 1;
  c.threads = threads;
  Sac agent(kObs, box(), c, 4);
  return train(agent);
}

TEST(Threads, Td3TrainsTheSameBitsOnAnyNumberOfThreads) {
  for (int critics : {2, 3, 5}) {
    const std::string one = td3(critics, 1);
    for (int threads : {2, 3})
      EXPECT_EQ(td3(critics, threads), one) << critics << " critics, " << threads << " threads";
  }
}

TEST(Threads, SacAndRedqTrainTheSameBitsOnAnyNumberOfThreads) {
  for (auto [critics, subset] : {std::pair{2, 0}, std::pair{5, 2}}) {
    const std::string one = sac(critics, subset, 1);
    for (int threads : {2, 3}) {
      EXPECT_EQ(sac(critics, subset, threads), one) << critics << " critics, " << threads << " threads";
    }
  }
}

TEST(Threads, AgentsRefuseFewerThanOneThread) {
  Td3Config t;
  t.threads = 0;
  EXPECT_THROW(Td3(kObs, box(), t, 1), std::invalid_argument);
  SacConfig s;
  s.threads = -1;
  EXPECT_THROW(Sac(kObs, box(), s, 1), std::invalid_argument);
}

}  // namespace
}  // namespace es
