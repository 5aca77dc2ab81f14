#pragma once
// CQL(H)'s conservative penalty (Kumar et al., 2020), the critic regularizer of CQL(TD3+BC): each critic's loss
// adds
//   P = w · mean_j [ log Σ_n exp(Q(s_j, a_nj) − log μ(a_nj)) − Q(s_j, a_j) ]
// over S proposal actions a_nj per state drawn from μ (importance-sampled, temperature 1, as CQL's min_q_version 3),
// with a_j the dataset's action: Q is pushed down where the proposals fall and up on the data. Pure functions.

#include "common/action_box.h"
#include "common/rng.h"
#include "common/types.h"

namespace es {

struct CqlConfig {
  float weight = 0.0f;  // w (CQL's min_q_weight); 0: no penalty. CQL's Gym setting is 5
  int samples = 10;     // proposals of each kind per state: uniform, the policy at s, the policy at s' (3x in all)
};

// One batch's proposals: sample n of state j in column n·B + j, S·B columns in all.
struct CqlProposals {
  Matrix action;       // act x S·B
  Matrix log_density;  // 1 x S·B, log μ(a) of each proposal under the distribution it was drawn from
};

// q (1 x (1 + S)·B) holds the data actions' values in columns 0 … B−1, then the proposals' in CqlProposals' order.
// Adds dP/dq into *grad_q (same shape) and returns P. Allocates nothing.
float add_conservative_penalty(const Eigen::Ref<const Matrix>& q, const Eigen::Ref<const Matrix>& log_density,
                               float weight, Matrix* grad_q);

// Proposal columns [first, first + count) of *p drawn uniformly over the box (log μ = −Σ_i log(high_i − low_i)).
void uniform_proposals(const ActionBox& box, Rng& rng, Eigen::Index first, Eigen::Index count, CqlProposals* p);
// The agents' start: sizes *p for 3n proposals per state of a batch of b (no allocation at a fixed b) and draws the
// first n·b uniformly; the policy's two kinds go into columns [n·b, 2n·b) and [2n·b, 3n·b).
void start_proposals(const ActionBox& box, Rng& rng, int n, Eigen::Index b, CqlProposals* p);
// Proposal columns [first, first + n·B) of *p: n draws per column j of mean (act x B) of mean_j + σ ⊙ ε, ε ~ N(0, I),
// clipped to the box; log μ is the Gaussian's density (the clip's mass at the box's faces is not counted).
void gaussian_proposals(const Eigen::Ref<const Matrix>& mean, const Vector& sigma, const ActionBox& box, Rng& rng,
                        int n, Eigen::Index first, CqlProposals* p);

}  // namespace es
