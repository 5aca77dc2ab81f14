#pragma once
// CQL(H)'s conservative penalty (Kumar et al., 2020), the critic regularizer of CQL(TD3+BC): each critic's loss
// adds
//   P = w · mean_j [ log Σ_n exp(Q(s_j, a_nj) − log μ(a_nj)) − Q(s_j, a_j) ]
// over S proposal actions a_nj per state drawn from μ (importance-sampled, temperature 1, as CQL's min_q_version 3),
// with a_j the dataset's action: Q is pushed down where the proposals fall and up on the data. Pure functions.

#include "common/action_box.h"
#include "common/rng.h"
#include "common/types.h"
#include "learner/critic_ensemble.h"

namespace es {

struct CqlConfig {
  float weight = 0.0f;  // w (CQL's min_q_weight); 0: no penalty. CQL's Gym setting is 5
  int samples = 10;     // proposals of each kind per state: uniform, the policy at s, the policy at s' (3x in all)
};

// q (1 x (1 + S)·B) holds the data actions' values in columns 0 … B−1, then the proposals', sample n of state j in
// column B + n·B + j; log_density (1 x S·B) is log μ of each proposal under the distribution it was drawn from.
// Adds dP/dq into *grad_q (same shape) and returns P. Allocates nothing.
float add_conservative_penalty(const Eigen::Ref<const Matrix>& q, const Eigen::Ref<const Matrix>& log_density,
                               float weight, Matrix* grad_q);

// One batch's proposals, as the critic ensemble's regularizer: the agent fills them each step.
class ConservativePenalty final : public CriticRegularizer {
 public:
  const Matrix& obs() const override { return states; }
  const Matrix& action() const override { return actions; }
  float add_loss(const Eigen::Ref<const Matrix>& q, Eigen::Index, Matrix* grad) const override {
    return add_conservative_penalty(q, log_density, weight, grad);
  }

  float weight = 0.0f;
  Matrix states;       // obs x S·B: the batch's states, once per sample
  Matrix actions;      // act x S·B
  Matrix log_density;  // 1 x S·B
};

// Proposal columns [first, first + count) of *p drawn uniformly over the box (log μ = −Σ_i log(high_i − low_i)).
void uniform_proposals(const ActionBox& box, Rng& rng, Eigen::Index first, Eigen::Index count,
                       ConservativePenalty* p);
// The agents' start: sizes *p for 3n proposals per state of the batch `obs` (no allocation at a fixed batch size),
// each at its state, and draws the first n·B uniformly; the policy's two kinds go into [n·B, 2n·B) and [2n·B, 3n·B).
void start_proposals(const ActionBox& box, Rng& rng, const Eigen::Ref<const Matrix>& obs, int n,
                     ConservativePenalty* p);
// Proposal columns [first, first + n·B) of *p: n draws per column j of mean (act x B) of mean_j + σ ⊙ ε, ε ~ N(0, I),
// clipped to the box; log μ is the Gaussian's density (the clip's mass at the box's faces is not counted).
void gaussian_proposals(const Eigen::Ref<const Matrix>& mean, const Vector& sigma, const ActionBox& box, Rng& rng,
                        int n, Eigen::Index first, ConservativePenalty* p);

}  // namespace es
