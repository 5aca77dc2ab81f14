#pragma once
// MCQ's critic regularizer (Lyu et al., 2022, mildly conservative Q-learning): each critic also regresses the
// policy's own actions, at the batch's states s and next states s', to pseudo-targets the behaviour supports,
//   L_k = λ·MSE(Q_k(s, a), y) + (1 − λ)·mean_ood (Q_k(s̃, ã) − y'(s̃))²,  ã ~ π(·|s̃),
//   y'(s̃) = min_k max_n Q_k(s̃, â_n),  â_1 … â_N decoded by the behaviour model (behavior_vae.h) at s̃,
// so actions the data does not support are pulled towards the best the data does, no lower (the paper's main form;
// its code has a special case for a few datasets, not built here).

#include "common/types.h"
#include "learner/critic_ensemble.h"

namespace es {

struct McqConfig {
  float lambda = 1.0f;  // λ, the weight of the data's regression; 1: no OOD term. MCQ's code default is 0.7
  int samples = 10;     // policy actions and behaviour actions per state (MCQ's num)
};

// y' per state: min over the rows (critics) of the max over each state's n draws, from q (K x n·B, draw d of state
// j in column d·B + j) into *target (1 x B).
void pseudo_targets(const Eigen::Ref<const Matrix>& q, int n, Matrix* target);

// The OOD columns of one batch as the critic ensemble's regularizer; the agent fills them each step.
class OodRegression final : public CriticRegularizer {
 public:
  const Matrix& obs() const override { return states; }
  const Matrix& action() const override { return actions; }
  float data_weight() const override { return lambda; }
  // (1 − λ)·mean over the N columns of (q − target)², and its gradient.
  float add_loss(const Eigen::Ref<const Matrix>& q, Eigen::Index batch, Matrix* grad) const override;

  float lambda = 1.0f;
  Matrix states;   // obs x N
  Matrix actions;  // act x N
  Matrix targets;  // 1 x N, y' of each column's state
};

}  // namespace es
