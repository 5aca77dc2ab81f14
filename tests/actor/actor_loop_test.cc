#include "actor/actor_loop.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/policy.h"

namespace es {
namespace {

// Keeps every transition it is given.
class CollectingSink final : public TransitionSink {
 public:
  void add(const TransitionBatch& b) override { batches.push_back(b); }
  std::vector<TransitionBatch> batches;
};

// Serves one fixed parameter vector as version 5.
class FixedPolicySource final : public PolicySource {
 public:
  explicit FixedPolicySource(std::vector<float> p) : params_(std::move(p)) {}
  std::optional<uint64_t> latest(uint64_t have, std::vector<float>* out) override {
    if (have >= 5) return std::nullopt;
    *out = params_;
    return 5;
  }

 private:
  std::vector<float> params_;
};

ActorLoop make_actor(int64_t start_steps, int batch_size, uint64_t seed = 1) {
  auto env = env::make_env("Hopper-v2");
  const ActionBox box(env->spec().action_low, env->spec().action_high);
  Policy policy(deterministic_policy_spec(env->spec().obs_dim, env->spec().act_dim, {16}), box);
  return ActorLoop(std::move(env), std::move(policy), {.noise_std = 0.1, .start_steps = start_steps}, seed,
                   batch_size);
}

TEST(ActorLoop, TransitionsChainAndEpisodeEndsAreFlagged) {
  ActorLoop actor = make_actor(1000000, 1);
  CollectingSink sink;
  std::vector<EpisodeEnd> ends;
  for (int i = 0; i < 600; ++i)
    if (auto e = actor.step(sink)) ends.push_back(*e);
  ASSERT_EQ(sink.batches.size(), 600u);
  ASSERT_FALSE(ends.empty()) << "random actions should topple Hopper within 600 steps";
  double ret = 0;
  size_t episode = 0;
  for (size_t t = 0; t < sink.batches.size(); ++t) {
    const TransitionBatch& b = sink.batches[t];
    ret += b.reward(0);
    const bool done = b.terminated(0) == 1.0f || b.truncated(0) == 1.0f;
    if (done) {
      ASSERT_LT(episode, ends.size());
      EXPECT_NEAR(ret, ends[episode].episode_return, 1e-3 * std::max(1.0, std::fabs(ret)));
      EXPECT_EQ(b.terminated(0) == 1.0f, ends[episode].terminated);
      ret = 0;
      ++episode;
    } else if (t + 1 < sink.batches.size()) {
      EXPECT_EQ(b.next_obs, sink.batches[t + 1].obs) << "next_obs must be the following obs within an episode";
    }
    EXPECT_TRUE((b.action.array().abs() <= 1.0f).all());
  }
  EXPECT_EQ(episode, ends.size());
}

TEST(ActorLoop, BatchesTransitionsAndFlushesTheRest) {
  ActorLoop actor = make_actor(1000000, 8);
  CollectingSink sink;
  for (int i = 0; i < 20; ++i) actor.step(sink);
  EXPECT_EQ(sink.batches.size(), 2u);
  actor.flush(sink);
  ASSERT_EQ(sink.batches.size(), 3u);
  EXPECT_EQ(sink.batches[2].size(), 4);
}

TEST(ActorLoop, ActsRandomlyUntilWeightsArriveThenWithThePolicyPlusNoise) {
  ActorLoop actor = make_actor(/*start_steps=*/0, 1, 2);
  CollectingSink sink;
  EXPECT_EQ(actor.policy_version(), 0u);
  // All-zero weights: the policy's action is exactly 0, so acted actions are pure exploration noise (std 0.1).
  FixedPolicySource source(std::vector<float>(static_cast<size_t>(nn::parameter_count(
                               deterministic_policy_spec(11, 3, {16}))), 0.0f));
  EXPECT_TRUE(actor.sync(source));
  EXPECT_FALSE(actor.sync(source)) << "same version twice";
  EXPECT_EQ(actor.policy_version(), 5u);
  double sq = 0;
  int n = 0;
  for (int i = 0; i < 300; ++i) {
    actor.step(sink);
    for (int k = 0; k < 3; ++k, ++n) sq += sink.batches.back().action(k, 0) * sink.batches.back().action(k, 0);
  }
  EXPECT_NEAR(std::sqrt(sq / n), 0.1, 0.015);
}

TEST(ActorLoop, SameSeedSameTransitions) {
  ActorLoop a = make_actor(1000000, 1, 9), b = make_actor(1000000, 1, 9);
  CollectingSink sa, sb;
  for (int i = 0; i < 200; ++i) {
    a.step(sa);
    b.step(sb);
    ASSERT_EQ(sa.batches.back().obs, sb.batches.back().obs);
    ASSERT_EQ(sa.batches.back().action, sb.batches.back().action);
  }
}

}  // namespace
}  // namespace es
