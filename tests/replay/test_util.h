#pragma once
// Transition helpers shared by the replay and wire tests.

#include <gtest/gtest.h>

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

// Every field of a equals b's.
inline void expect_same_transitions(const TransitionBatch& a, const TransitionBatch& b) {
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.reward, b.reward);
  EXPECT_EQ(a.next_obs, b.next_obs);
  EXPECT_EQ(a.terminated, b.terminated);
  EXPECT_EQ(a.truncated, b.truncated);
}

}  // namespace es::test
