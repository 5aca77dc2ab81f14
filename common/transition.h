#pragma once
// A batch of transitions, one column per transition: what actors send, what the replay stores and what the learner
// samples. Per-transition scalars are 1 x n matrices, so every field binds to Eigen::Ref<const Matrix> without
// a copy. terminated and truncated are kept apart (Gym semantics): only terminated stops the bootstrap.

#include <array>
#include <string>

#include "common/types.h"

namespace es {

struct TransitionBatch {
  Matrix obs;             // obs_dim x n
  Matrix action;          // act_dim x n
  Matrix reward;          // 1 x n
  Matrix next_obs;        // obs_dim x n
  Matrix terminated;      // 1 x n, 0 or 1
  Matrix truncated;       // 1 x n, 0 or 1 (time limit); the learner ignores it

  Eigen::Index size() const { return reward.cols(); }
  int obs_dim() const { return static_cast<int>(obs.rows()); }
  int act_dim() const { return static_cast<int>(action.rows()); }
  // Sizes every field for n transitions; allocates only when a size changes.
  void resize(int obs_dim, int act_dim, Eigen::Index n);
};

// The six fields, in the order every file format lays them out (replay snapshot and journal).
inline std::array<const Matrix*, 6> fields(const TransitionBatch& b) {
  return {&b.obs, &b.action, &b.reward, &b.next_obs, &b.terminated, &b.truncated};
}
inline std::array<Matrix*, 6> fields(TransitionBatch& b) {
  return {&b.obs, &b.action, &b.reward, &b.next_obs, &b.terminated, &b.truncated};
}

// Empty when the batch is well formed for these dimensions; otherwise a message naming the first problem
// (field, transition index, value), so an edge that receives untrusted data can refuse it precisely.
std::string validate(const TransitionBatch& batch, int obs_dim, int act_dim);

}  // namespace es
