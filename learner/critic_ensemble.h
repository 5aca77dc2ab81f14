#pragma once
// K critics Q_k(s, a) with their target copies and optimizers — the part TD3, SAC and REDQ share. It computes
// the ES-penalized bootstrap value from the target critics, regresses every critic to one target, and gives the
// actor the gradient of the critics' mean with respect to the action. Allocates nothing at a fixed batch size.

#include <span>
#include <vector>

#include "common/binary_io.h"
#include "common/nn/adam.h"
#include "common/nn/mlp.h"
#include "common/rng.h"
#include "learner/es_target.h"

namespace es {

class CriticEnsemble {
 public:
  CriticEnsemble(int obs_dim, int act_dim, int critics, const std::vector<int>& hidden, float lr, Rng& init_rng);

  int size() const { return static_cast<int>(critics_.size()); }
  const nn::Mlp& critic(int k) const { return critics_[k]; }
  const nn::Mlp& target(int k) const { return targets_[k]; }

  // next_value (1 x B) = min − α·std over the target critics at (s', a') — over all K, or over `subset` (REDQ's
  // random M) when it is not empty. Returns the batch's ensemble disagreement (mean std over all K).
  float next_value(const Eigen::Ref<const Matrix>& next_obs, const Eigen::Ref<const Matrix>& next_action,
                   const EsConfig& es, std::span<const int> subset, Matrix* next_value);
  // One Adam step of every critic on MSE(Q_k(s, a), target). Returns the summed loss; *q_mean = mean Q(s, a).
  float regress(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                const Eigen::Ref<const Matrix>& target, float* q_mean);
  // d mean_k Q_k(s, a) / da (act x B) into *grad_action, without touching the critics' parameter gradients.
  // Returns mean over k and the batch of Q_k(s, a).
  float mean_q_action_gradient(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                               Matrix* grad_action);
  void update_targets(float tau);

  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  void stage(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action);

  int obs_dim_;
  std::vector<nn::Mlp> critics_, targets_;
  std::vector<nn::Adam> optimizers_;
  Matrix state_action_;  // (obs + act) x B
  Matrix q_next_;        // K x B (or |subset| x B)
  Matrix q_subset_;
  Matrix grad_q_;        // 1 x B
};

// Writes a network's parameter count and values; load_params refuses another count, naming `what`.
void save_params(BinaryWriter& w, const nn::Mlp& net);
void load_params(BinaryReader& r, nn::Mlp& net, const char* what);

}  // namespace es
