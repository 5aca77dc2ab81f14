#pragma once
// One actor: steps its own env with the newest policy it has, adds exploration noise, and hands transitions to a
// TransitionSink in batches. The same loop runs inside es-train and inside each es-actor process.
// Not thread-safe; step() allocates nothing.

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "common/env/env.h"
#include "common/policy.h"
#include "common/rng.h"
#include "common/seams.h"

namespace es {

struct ExplorationConfig {
  double noise_std = 0.1;      // Gaussian noise on a deterministic policy, x action half-range (TD3's expl_noise)
  int64_t start_steps = 25000; // uniform random actions for this many steps of this actor
};

struct EpisodeEnd {
  double episode_return;
  int64_t length;
  bool terminated;  // false: cut by the time limit
};

class ActorLoop {
 public:
  // batch_size transitions are gathered before each sink.add() (1 in es-train, so the learner sees each at once).
  ActorLoop(std::unique_ptr<env::Env> env, Policy policy, ExplorationConfig exploration, uint64_t seed,
            int batch_size = 1);

  // Pulls weights from the source when it has a newer version. Returns true if they changed.
  bool sync(PolicySource& source);
  // Acts once; returns the episode's summary when this step ended it (and the env was reset).
  std::optional<EpisodeEnd> step(TransitionSink& sink);
  // Sends any transitions gathered but not yet sent.
  void flush(TransitionSink& sink);

  // True when the next step begins a new batch (nothing gathered since the last sink.add()).
  bool between_batches() const { return pending_count_ == 0; }
  int64_t steps() const { return steps_; }
  uint64_t policy_version() const { return policy_version_; }
  const env::Env& env() const { return *env_; }
  void save(BinaryWriter& w) const;
  // Restores counters and the Rng, then starts a fresh episode (an env mid-episode is not checkpointed).
  void load(BinaryReader& r);

 private:
  void choose_action();
  void begin_episode();

  std::unique_ptr<env::Env> env_;
  Policy policy_;
  ExplorationConfig exploration_;
  Rng rng_;
  int batch_size_;
  uint64_t policy_version_ = 0;
  int64_t steps_ = 0;
  double episode_return_ = 0.0;
  int64_t episode_length_ = 0;

  std::vector<double> obs_, next_obs_, action_;
  std::vector<float> params_;
  TransitionBatch pending_;
  Eigen::Index pending_count_ = 0;
};

}  // namespace es
