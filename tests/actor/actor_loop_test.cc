#include "actor/actor_loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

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

Policy hopper_policy(const std::vector<int>& hidden = {16}) {
  const auto env = env::make_env("Hopper-v2");
  return Policy(deterministic_policy_spec(env->spec().obs_dim, env->spec().act_dim, hidden),
                ActionBox(env->spec().action_low, env->spec().action_high));
}

ActorLoop make_actor(int64_t start_steps, int batch_size, uint64_t seed = 1, int envs = 1, double noise_std = 0.1) {
  std::vector<std::unique_ptr<env::Env>> hoppers;
  for (int i = 0; i < envs; ++i) hoppers.push_back(env::make_env("Hopper-v2"));
  return ActorLoop(std::move(hoppers), hopper_policy(), {.noise_std = noise_std, .start_steps = start_steps}, seed,
                   batch_size);
}

// The transitions the sink got, one column each, in order.
std::vector<TransitionBatch> columns(const CollectingSink& sink) {
  std::vector<TransitionBatch> out;
  for (const TransitionBatch& b : sink.batches)
    for (Eigen::Index j = 0; j < b.size(); ++j) {
      TransitionBatch t;
      t.resize(b.obs_dim(), b.act_dim(), 1);
      t.obs = b.obs.col(j);
      t.action = b.action.col(j);
      t.reward = b.reward.col(j);
      t.next_obs = b.next_obs.col(j);
      t.terminated = b.terminated.col(j);
      t.truncated = b.truncated.col(j);
      out.push_back(std::move(t));
    }
  return out;
}

TEST(ActorLoop, TransitionsChainAndEpisodeEndsAreFlagged) {
  ActorLoop actor = make_actor(1000000, 1);
  CollectingSink sink;
  std::vector<EpisodeEnd> ends;
  for (int i = 0; i < 600; ++i)
    for (const EpisodeEnd& e : actor.step(sink)) ends.push_back(e);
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

TEST(ActorLoop, SeveralEnvsTakeTurnsEachWithItsOwnChainOfTransitions) {
  constexpr int kEnvs = 3;
  ActorLoop actor = make_actor(1000000, 2 * kEnvs, 4, kEnvs);
  ASSERT_EQ(actor.num_envs(), kEnvs);
  CollectingSink sink;
  std::vector<std::vector<EpisodeEnd>> ends_by_round;
  for (int round = 0; round < 300; ++round) {
    const auto ends = actor.step(sink);
    ends_by_round.emplace_back(ends.begin(), ends.end());
  }
  EXPECT_EQ(actor.steps(), 300 * kEnvs);
  const std::vector<TransitionBatch> stream = columns(sink);
  ASSERT_EQ(stream.size(), 300u * kEnvs) << "whole batches of 6 cover the 900 transitions";
  std::vector<double> returns(kEnvs, 0.0);
  int episodes = 0;
  for (size_t t = 0; t < stream.size(); ++t) {
    const int e = static_cast<int>(t % kEnvs);
    const size_t round = t / kEnvs;
    returns[e] += stream[t].reward(0);
    if (stream[t].terminated(0) == 1.0f || stream[t].truncated(0) == 1.0f) {
      // This round's ends come in env order, one for each env whose episode ended in it.
      int before = 0;
      for (int f = 0; f < e; ++f) {
        const TransitionBatch& other = stream[round * kEnvs + f];
        before += other.terminated(0) == 1.0f || other.truncated(0) == 1.0f;
      }
      ASSERT_LT(before, static_cast<int>(ends_by_round[round].size()));
      EXPECT_NEAR(ends_by_round[round][before].episode_return, returns[e], 1e-3 * std::max(1.0, returns[e]));
      returns[e] = 0;
      ++episodes;
    } else if (t + kEnvs < stream.size()) {
      EXPECT_EQ(stream[t].next_obs, stream[t + kEnvs].obs) << "env " << e << "'s next_obs is its following obs";
    }
  }
  int reported = 0;
  for (const auto& ends : ends_by_round) reported += static_cast<int>(ends.size());
  EXPECT_EQ(reported, episodes);
  EXPECT_GT(episodes, kEnvs) << "random actions topple each Hopper within 300 steps";
  EXPECT_NE(stream[0].obs, stream[1].obs) << "each env starts from its own reset noise";
}

TEST(ActorLoop, SeveralEnvsActAsThePolicyDoesForEachObservationAlone) {
  constexpr int kEnvs = 4;
  ActorLoop actor = make_actor(/*start_steps=*/0, kEnvs, 6, kEnvs, /*noise_std=*/0.0);
  Policy reference = hopper_policy();
  Rng rng(3);
  std::vector<float> params(static_cast<size_t>(reference.num_params()));
  for (float& p : params) p = static_cast<float>(rng.uniform(-0.5, 0.5));
  reference.set_params(params);
  FixedPolicySource source(params);
  ASSERT_TRUE(actor.sync(source));
  CollectingSink sink;
  for (int round = 0; round < 50; ++round) actor.step(sink);
  std::vector<double> obs(11), action(3);
  for (const TransitionBatch& t : columns(sink)) {
    for (int i = 0; i < 11; ++i) obs[i] = t.obs(i, 0);  // the float the policy was given
    reference.act(obs, action);
    // Up to rounding: the 3-row output layer takes another kernel at a batch of 4 than at a batch of 1.
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(t.action(i, 0), action[i], 1e-6);
  }
}

// Saved mid-episode, an actor loaded into another (other seed, fresh envs) replays each env's episode and then
// goes on exactly as the saved one does.
// Two Hopper envs, 45 rounds in (both mid-episode), saved into *state.
ActorLoop saved_mid_episode(std::stringstream* state) {
  ActorLoop a = make_actor(1000000, 2, 3, 2);
  CollectingSink ignored;
  for (int i = 0; i < 45; ++i) a.step(ignored);
  BinaryWriter w(*state);
  a.save(w);
  return a;
}

TEST(ActorLoop, LoadedActorContinuesEveryEpisodeBitForBit) {
  std::stringstream state;
  ActorLoop a = saved_mid_episode(&state);
  ActorLoop b = make_actor(1000000, 2, 77, 2);
  BinaryReader r(state, "actor");
  EXPECT_EQ(b.load(r), 0) << "every episode should replay exactly";
  EXPECT_EQ(b.steps(), a.steps());
  CollectingSink sa, sb;
  std::vector<double> returns_a, returns_b;
  for (int i = 0; i < 150; ++i) {
    for (const EpisodeEnd& e : a.step(sa)) returns_a.push_back(e.episode_return);
    for (const EpisodeEnd& e : b.step(sb)) returns_b.push_back(e.episode_return);
  }
  ASSERT_EQ(sa.batches.size(), sb.batches.size());
  for (size_t t = 0; t < sa.batches.size(); ++t) {
    ASSERT_EQ(sa.batches[t].obs, sb.batches[t].obs) << "transition " << t;
    ASSERT_EQ(sa.batches[t].action, sb.batches[t].action) << "transition " << t;
    ASSERT_EQ(sa.batches[t].reward, sb.batches[t].reward) << "transition " << t;
  }
  ASSERT_FALSE(returns_a.empty());
  EXPECT_EQ(returns_a, returns_b) << "the returns of the episodes that straddle the save must include their start";
}

// An episode that does not replay to the saved observation (here: envs without reset noise) starts afresh.
TEST(ActorLoop, EpisodeThatDoesNotReplayStartsAfresh) {
  std::stringstream state;
  const ActorLoop a = saved_mid_episode(&state);
  std::vector<std::unique_ptr<env::Env>> exact;
  for (int i = 0; i < 2; ++i) exact.push_back(env::make_env("Hopper-v2", {.reset_noise_scale = 0.0}));
  ActorLoop b(std::move(exact), hopper_policy(), {.start_steps = 1000000}, 3, 2);
  BinaryReader r(state, "actor");
  EXPECT_EQ(b.load(r), 2);
  EXPECT_EQ(b.steps(), a.steps());
  CollectingSink sb;
  EXPECT_NO_THROW(b.step(sb));
}

TEST(ActorLoop, RefusesABatchThatIsNoMultipleOfTheEnvs) {
  EXPECT_THROW(make_actor(0, 16, 1, 3), std::invalid_argument);
  EXPECT_THROW(make_actor(0, 0, 1, 1), std::invalid_argument);
  EXPECT_NO_THROW(make_actor(0, 15, 1, 3));
}

}  // namespace
}  // namespace es
