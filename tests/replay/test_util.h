#pragma once
// Helpers shared by the replay tests.

#include "common/transition.h"

namespace es::test {

// A batch whose every field encodes the transition id, so any mix-up shows: obs = id, action = -id,
// reward = 10 id, next_obs = id + 0.5, terminated = (id % 3 == 0), truncated = (id % 5 == 0).
inline TransitionBatch numbered(int first, int n, int obs_dim = 3, int act_dim = 2) {
  TransitionBatch b;
  b.resize(obs_dim, act_dim, n);
  for (int i = 0; i < n; ++i) {
    const float id = static_cast<float>(first + i);
    b.obs.col(i).setConstant(id);
    b.action.col(i).setConstant(-id);
    b.reward(i) = id * 10;
    b.next_obs.col(i).setConstant(id + 0.5f);
    b.terminated(i) = (first + i) % 3 == 0;
    b.truncated(i) = (first + i) % 5 == 0;
  }
  return b;
}

}  // namespace es::test
