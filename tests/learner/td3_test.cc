#include "learner/td3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "common/policy.h"
#include "common/rng.h"
#include "tests/learner/bandit.h"

namespace es {
namespace {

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

TEST(Td3, RefusesFewerThanTwoCritics) {
  EXPECT_THROW(Td3(2, unit_box(1), small_config(1, 0.0f), 0), std::invalid_argument);
}

}  // namespace
}  // namespace es
