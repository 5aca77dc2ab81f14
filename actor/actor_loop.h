#pragma once
// One actor: steps its own envs with the newest policy it has, adds exploration noise, and hands transitions to a
// TransitionSink in batches. The same loop runs inside es-train (one env) and inside each es-actor process.
// Several envs take turns: each step() acts for all of them in one batched forward pass (the policy's weights are
// read once, not once per env), then steps them in order, so the transitions go to the sink round-robin (env 0,
// 1, …, n−1, 0, …), every env restarting at once when its episode ends. Not thread-safe; step() allocates nothing.

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "common/env/env.h"
#include "common/policy.h"
#include "common/rng.h"
#include "common/seams.h"

namespace es {

struct ExplorationConfig {
  double noise_std = 0.1;      // Gaussian noise on a deterministic policy, x action half-range (TD3's expl_noise)
  int64_t start_steps = 25000; // uniform random actions for this many env steps of this actor (all its envs)
};

struct EpisodeEnd {
  double episode_return;
  int64_t length;
  bool terminated;  // false: cut by the time limit
};

class ActorLoop {
 public:
  // batch_size transitions are gathered before each sink.add() (1 in es-train, so the learner sees each at once);
  // it must be a multiple of the number of envs, so that weights taken between batches act on whole rounds.
  ActorLoop(std::vector<std::unique_ptr<env::Env>> envs, Policy policy, ExplorationConfig exploration, uint64_t seed,
            int batch_size = 1);
  ActorLoop(std::unique_ptr<env::Env> env, Policy policy, ExplorationConfig exploration, uint64_t seed,
            int batch_size = 1);

  // Pulls weights from the source when it has a newer version. Returns true if they changed.
  bool sync(PolicySource& source);
  // Acts once in every env; returns the episodes this round ended (their envs were reset), valid until the next step.
  std::span<const EpisodeEnd> step(TransitionSink& sink);
  // Sends any transitions gathered but not yet sent.
  void flush(TransitionSink& sink);

  // True when the next step begins a new batch (nothing gathered since the last sink.add()).
  bool between_batches() const { return pending_count_ == 0; }
  int num_envs() const { return static_cast<int>(slots_.size()); }
  // Env steps, summed over the envs.
  int64_t steps() const { return steps_; }
  uint64_t policy_version() const { return policy_version_; }
  // Counters, the Rng and each env's episode in progress: a loaded actor continues bit for bit. Call between
  // batches (transitions gathered but not sent are not saved).
  void save(BinaryWriter& w) const;
  // Returns the number of envs whose episode did not replay to the saved observation (another model file or
  // MuJoCo build): those start a fresh episode instead, and the run goes on.
  int load(BinaryReader& r);

 private:
  // An env and its episode so far, kept as the Rng state its reset drew from and the actions since: MuJoCo's
  // state (warm starts and derived fields included, which the next step and reward read) has no portable
  // serialization, but replaying the same calls restores it bit for bit.
  struct Slot {
    std::unique_ptr<env::Env> env;
    double episode_return = 0.0;
    int64_t episode_length = 0;
    Rng reset_rng{0};  // set by begin_episode
    std::vector<double> actions;  // episode_length × act_dim used; sized for the time limit
  };
  void choose_actions();
  void begin_episode(int e);
  // Rebuilds env e's episode from its slot's reset_rng and first `length` actions; false unless it ends exactly
  // where the checkpoint did.
  bool replay_episode(int e, int64_t length, double episode_return, std::span<const double> saved_obs);
  std::span<double> obs(int e) { return {obs_.data() + e * obs_dim_, static_cast<size_t>(obs_dim_)}; }
  std::span<double> next_obs(int e) { return {next_obs_.data() + e * obs_dim_, static_cast<size_t>(obs_dim_)}; }
  std::span<double> action(int e) { return {action_.data() + e * act_dim_, static_cast<size_t>(act_dim_)}; }

  std::vector<Slot> slots_;
  int obs_dim_, act_dim_;
  Policy policy_;
  ExplorationConfig exploration_;
  Rng rng_;
  int batch_size_;
  uint64_t policy_version_ = 0;
  int64_t steps_ = 0;

  std::vector<double> obs_, next_obs_, action_;  // env after env
  std::vector<float> params_;
  std::vector<EpisodeEnd> ends_;
  TransitionBatch pending_;
  Eigen::Index pending_count_ = 0;
};

}  // namespace es
