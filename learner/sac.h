#pragma once
// SAC (Haarnoja et al., 2018) with a K-critic ensemble and the ES target, and REDQ (Chen et al., 2021) as its
// configuration: critics regress to y = r + γ(1−terminated)[min_i Q'_i − α_es·std_i Q'_i − α·log π(a'|s')] with
// a' ~ π(s'); the actor minimizes mean(α·log π − mean_k Q_k) (the paper's Eq. 5); α is tuned towards a target
// entropy. REDQ = 10 critics, the target minimum over a random subset of 2, 20 updates per env step, one actor
// update per env step, no ES penalty. With cql.weight > 0 every critic also carries CQL(H)'s conservative penalty
// (Kumar et al.'s CQL with bc_alpha 0): its proposals are uniform over the box, a ~ π(·|s) and a ~ π(·|s') with
// their log-probabilities, all evaluated at s, as CQL's reference code does. With mcq.lambda < 1 it is MCQ
// (ood_regression.h): a behaviour model (behavior_vae.h) trains alongside, and every critic also regresses the
// policy's actions at s and s' to the behaviour's best value there.

#include <optional>
#include <vector>

#include "common/action_box.h"
#include "common/nn/adam.h"
#include "common/nn/thread_pool.h"
#include "common/rng.h"
#include "learner/agent.h"
#include "learner/behavior_vae.h"
#include "learner/conservative_penalty.h"
#include "learner/critic_ensemble.h"
#include "learner/ood_regression.h"
#include "learner/tanh_gaussian.h"

namespace es {

struct SacConfig {
  int critics = 2;
  std::vector<int> hidden = {256, 256};
  float actor_lr = 3e-4f;
  float critic_lr = 3e-4f;
  float alpha_lr = 3e-4f;
  float gamma = 0.99f;
  float tau = 0.005f;
  float initial_alpha = 1.0f;
  bool auto_alpha = true;       // false: α stays at initial_alpha
  float target_entropy = 0.0f;  // 0: −|A|
  int target_subset = 0;        // critics in the target minimum; 0: all (SAC), 2: REDQ's M
  int policy_delay = 1;         // critic updates per actor (and α) update; REDQ: its UTD, 20
  float bc_alpha = 0.0f;        // SAC+BC: TD3+BC's cloning term on the sampled action (behavior_cloning.h); 0: none
  CqlConfig cql;                // conservative penalty on the critics; weight 0 = none
  McqConfig mcq;                // MCQ's OOD regression; λ 1 = none
  bool actor_on_min = false;    // the actor ascends min_k Q_k (SAC's and MCQ's references) instead of the mean
  TanhGaussianLimits head;      // the policy head's clamps (MCQ: its reference's, kRlkitLimits)
  BehaviorVaeConfig vae;        // MCQ's behaviour model
  EsConfig es;
  int threads = 1;              // learner threads (critics and layer products are shared); any count, same bits
};

// REDQ's target subset: *out = m distinct indices of 0 … pool->size()−1, uniformly, by a partial Fisher–Yates
// shuffle of *pool, which is scratch: it is reset first, so the draw depends on rng alone and a resumed agent
// (whose checkpoint holds the Rng) draws the subsets the saved one would have. m = 0 leaves *out empty (all critics).
void random_subset(int m, Rng& rng, std::vector<int>* pool, std::vector<int>* out);

class Sac final : public Agent {
 public:
  Sac(int obs_dim, ActionBox box, SacConfig config, uint64_t seed);

  UpdateStats update(const TransitionBatch& batch) override;
  int64_t updates() const override { return updates_; }
  void rest() override { pool_.rest(); }
  int64_t policy_updates() const override { return updates_ / config_.policy_delay; }
  const nn::MlpSpec& policy_spec() const override { return actor_.spec(); }
  Eigen::Map<const Vector> policy_params() const override { return actor_.params(); }
  // Read-only, for checks against other implementations (bench/update_parity.py).
  const CriticEnsemble& critics() const { return critics_; }
  void save(BinaryWriter& w) const override;
  void load(BinaryReader& r) override;

  float alpha() const;

 private:
  // CQL's proposals for this batch into proposals_: uniform, then drawn from π(·|s), then from π(·|s').
  void propose(const TransitionBatch& batch);
  // n draws of π(·|s) per state of obs (obs x B) into columns [first, first + n·B) of *actions, draw-major; their
  // log-probabilities into *log_prob's same columns when given.
  void draw_policy_actions(const Eigen::Ref<const Matrix>& obs, int n, Eigen::Index first, Matrix* actions,
                           Matrix* log_prob);
  // MCQ's OOD columns and pseudo-targets for this batch into ood_ (the behaviour model has taken its step).
  void pseudo_label(const TransitionBatch& batch);

  ActionBox box_;
  SacConfig config_;
  Rng rng_;
  int64_t updates_ = 0;
  nn::ThreadPool pool_;  // before the networks that run on it
  nn::Mlp actor_;
  nn::Adam actor_opt_;
  CriticEnsemble critics_;
  Vector log_alpha_, grad_log_alpha_;  // 1 entry; Vectors so Adam steps them like any parameter
  nn::Adam alpha_opt_;
  std::optional<BehaviorVae> vae_;  // MCQ only
  std::vector<int> subset_pool_, subset_;
  // Workspace, sized once per batch size.
  TanhGaussianDraw draw_, proposal_draw_;
  Matrix next_value_, target_, grad_action_, grad_log_prob_, grad_out_, bc_diff_, repeated_out_;
  ConservativePenalty proposals_;
  OodRegression ood_;
  Matrix behaviour_actions_, behaviour_q_, state_targets_;
};

}  // namespace es
