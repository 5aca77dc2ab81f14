#pragma once
// TD3 (Fujimoto et al., 2018) with a K-critic ensemble and the ES target: every critic regresses to
// y = r + γ(1−terminated)[min_i Q'_i − α·std_i Q'_i] at the smoothed target action, and the delayed actor
// ascends the mean of the K critics (the paper's Eq. 5). K = 2, α = 0 is the original TD3.

#include <vector>

#include "common/action_box.h"
#include "common/nn/adam.h"
#include "common/rng.h"
#include "learner/agent.h"
#include "learner/es_target.h"

namespace es {

struct Td3Config {
  int critics = 2;
  std::vector<int> hidden = {256, 256};
  float actor_lr = 3e-4f;
  float critic_lr = 3e-4f;
  float gamma = 0.99f;
  float tau = 0.005f;
  float policy_noise = 0.2f;  // target smoothing noise std, in units of the action half-range
  float noise_clip = 0.5f;    // and its clip, same units
  int policy_delay = 2;       // actor and target networks update every policy_delay critic steps
  EsConfig es;
};

class Td3 final : public Agent {
 public:
  Td3(int obs_dim, ActionBox box, Td3Config config, uint64_t seed);

  UpdateStats update(const TransitionBatch& batch) override;
  int64_t updates() const override { return updates_; }
  const nn::MlpSpec& policy_spec() const override { return actor_.spec(); }
  Eigen::Map<const Vector> policy_params() const override { return actor_.params(); }
  void save(BinaryWriter& w) const override;
  void load(BinaryReader& r) override;

 private:
  void resize_workspace(Eigen::Index batch);
  float update_critics(const TransitionBatch& batch, UpdateStats* stats);
  float update_actor(const TransitionBatch& batch);

  int obs_dim_;
  ActionBox box_;
  Td3Config config_;
  Rng rng_;
  int64_t updates_ = 0;

  nn::Mlp actor_, actor_target_;
  std::vector<nn::Mlp> critics_, critic_targets_;
  nn::Adam actor_opt_;
  std::vector<nn::Adam> critic_opts_;

  // Workspace, sized once per batch size: the hot loop allocates nothing.
  Matrix state_action_;  // (obs + act) x B: [s'; a'] for targets, then [s; a] for critics, then [s; π(s)]
  Matrix q_next_;        // K x B
  Matrix next_value_, target_, grad_q_;  // 1 x B
  Matrix grad_action_;   // act x B
};

}  // namespace es
