#pragma once
// TD3 (Fujimoto et al., 2018) with a K-critic ensemble and the ES target: every critic regresses to
// y = r + γ(1−terminated)[min_i Q'_i − α·std_i Q'_i] at the smoothed target action, and the delayed actor
// ascends the mean of the K critics (the paper's Eq. 5). K = 2, α = 0 is the original TD3. With bc_alpha > 0 it
// is TD3+BC (Fujimoto & Gu, 2021), for offline data: the actor's loss adds behaviour cloning,
// −λ·mean Q(s, π(s)) + mean (π(s) − a)², with λ = bc_alpha / mean|Q(s, π(s))| held fixed in each step. With
// cql.weight > 0 every critic also carries CQL(H)'s conservative penalty (CQL(TD3+BC) with bc_alpha): its proposals
// are uniform over the box and π(s) and π(s') with Gaussian noise of the target smoothing's std, all at s.

#include <vector>

#include "common/action_box.h"
#include "common/nn/adam.h"
#include "common/nn/thread_pool.h"
#include "common/rng.h"
#include "learner/agent.h"
#include "learner/conservative_penalty.h"
#include "learner/critic_ensemble.h"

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
  int actor_critics = 0;      // the actor ascends the mean of the first N critics: 0 = all K (the paper's Eq. 5),
                              // 1 = Q1 alone (Fujimoto's TD3)
  float bc_alpha = 0.0f;       // TD3+BC's α (its paper: 2.5); 0 = no behaviour cloning
  CqlConfig cql;              // conservative penalty on the critics; weight 0 = none
  EsConfig es;
  int threads = 1;            // learner threads (critics and layer products are shared); any count, same bits
};

class Td3 final : public Agent {
 public:
  Td3(int obs_dim, ActionBox box, Td3Config config, uint64_t seed);

  UpdateStats update(const TransitionBatch& batch) override;
  int64_t updates() const override { return updates_; }
  void rest() override { pool_.rest(); }
  int64_t policy_updates() const override { return updates_ / config_.policy_delay; }
  const nn::MlpSpec& policy_spec() const override { return actor_.spec(); }
  Eigen::Map<const Vector> policy_params() const override { return actor_.params(); }
  // Read-only, for checks against other implementations (bench/update_parity.py).
  const CriticEnsemble& critics() const { return critics_; }
  const nn::Mlp& actor() const { return actor_; }  // grads(): the last actor step's dL/dθ
  void save(BinaryWriter& w) const override;
  void load(BinaryReader& r) override;

 private:
  // The box action of the tanh output `pre` (act x B), written into *action.
  void to_box(const Matrix& pre, Matrix* action) const;
  // CQL's proposals for this batch into proposals_: uniform, then around π(s), then around π(s').
  void propose(const TransitionBatch& batch);

  ActionBox box_;
  Td3Config config_;
  Rng rng_;
  int64_t updates_ = 0;
  nn::ThreadPool pool_;  // before the networks that run on it
  nn::Mlp actor_, actor_target_;
  nn::Adam actor_opt_;
  CriticEnsemble critics_;
  // Workspace, sized once per batch size.
  Matrix action_, next_value_, target_, grad_action_, bc_diff_;
  Vector grad_scale_, proposal_sigma_;
  ConservativePenalty proposals_;
};

}  // namespace es
