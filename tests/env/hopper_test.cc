// Hopper-v2 semantics: observation layout, each reward term, termination thresholds, time limit, reset noise and
// determinism, all on chosen states.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::expect_control_cost_uses_unclipped_action;
using testing::expect_reward_formula_on_contact;
using testing::expect_termination_on_step_1000_is_not_truncation;
using testing::expect_truncation_at_step_1000;
using testing::kHopperQpos0;
using testing::kZeroQvel;
using testing::make_hopper;

using State = std::array<double, 6>;
using Obs = std::array<double, 11>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::array<double, 3> kZeroAction = {0.0, 0.0, 0.0};

// Hopper with its foot 0.25 m above the floor: nothing touches anything for a step.
constexpr State kInAir = {0.0, 1.5, 0.0, 0.0, 0.0, 0.0};

// An env that has been reset (so step() is allowed) and then put in a chosen state.
std::unique_ptr<Hopper> hopper_at(const State& qpos, const State& qvel) {
  auto env = make_hopper(testing::noise_options(0));
  Rng rng(0);
  Obs obs;
  env->reset(rng, obs);
  env->set_state(qpos, qvel);
  return env;
}

bool healthy_at(const State& qpos, const State& qvel = kZeroQvel) { return hopper_at(qpos, qvel)->healthy(); }

State with(State s, int i, double v) {
  s[i] = v;
  return s;
}

TEST(HopperObservation, LayoutIsQposFromHeightThenClippedQvel) {
  const State qpos = {0.3, 1.1, 0.05, -0.2, -0.3, 0.1};
  const State qvel = {1.5, -2.0, 3.0, 12.0, -15.0, 0.5};
  auto env = hopper_at(qpos, qvel);
  Obs obs;
  env->observe(obs);
  const Obs expected = {1.1, 0.05, -0.2, -0.3, 0.1, 1.5, -2.0, 3.0, 10.0, -10.0, 0.5};
  for (int i = 0; i < 11; ++i) EXPECT_EQ(obs[i], expected[i]) << "obs[" << i << "]";
}

TEST(HopperObservation, ClipIsAtTenOnEveryVelocity) {
  for (int i = 0; i < 6; ++i) {
    auto env = hopper_at(kInAir, with(with(kZeroQvel, i, 10.5), (i + 1) % 6, -9.75));
    Obs obs;
    env->observe(obs);
    EXPECT_EQ(obs[5 + i], 10.0) << "qvel[" << i << "]";
    EXPECT_EQ(obs[5 + (i + 1) % 6], -9.75) << "qvel[" << (i + 1) % 6 << "]";
  }
  auto env = hopper_at(kInAir, {10.0, -10.0, 0, 0, 0, 0});
  Obs obs;
  env->observe(obs);
  EXPECT_EQ(obs[5], 10.0);
  EXPECT_EQ(obs[6], -10.0);
}

TEST(HopperObservation, StepObservationIsTheStateAfterTheStep) {
  auto env = hopper_at(kInAir, {0.5, -1.0, 2.0, -30.0, -4.0, 1.0});
  Obs obs;
  env->step(std::array{0.5, -0.5, 0.25}, obs);
  const mjData* d = env->data();
  for (int i = 0; i < 5; ++i) EXPECT_EQ(obs[i], d->qpos[i + 1]) << i;
  for (int i = 0; i < 6; ++i) EXPECT_EQ(obs[5 + i], std::clamp(d->qvel[i], -10.0, 10.0)) << i;
  EXPECT_LT(d->qvel[3], -10.0) << "the test should exercise the clip";
}

TEST(HopperReward, ForwardVelocityTermIsDisplacementOverDt) {
  // Free flight with no action and no joint motion: rootx moves at exactly its initial 1 m/s.
  auto env = hopper_at(kInAir, {1.0, 0, 0, 0, 0, 0});
  const double x_before = env->data()->qpos[0];
  Obs obs;
  const StepResult r = env->step(kZeroAction, obs);
  const double x_after = env->data()->qpos[0];
  EXPECT_NEAR(x_after - x_before, 0.008, 1e-9);
  EXPECT_NEAR(r.reward, (x_after - x_before) / 0.008 + 1.0, 1e-12);
  EXPECT_NEAR(r.reward, 2.0, 1e-6);
  EXPECT_FALSE(r.terminated);

  auto backwards = hopper_at(kInAir, {-2.0, 0, 0, 0, 0, 0});
  EXPECT_NEAR(backwards->step(kZeroAction, obs).reward, -1.0, 1e-6);
}

TEST(HopperReward, MatchesFormulaWithActionOnContact) {
  // A non-trivial action, its control cost written out.
  expect_reward_formula_on_contact("Hopper-v2", {0.3, -0.5, 0.9}, 30, /*may_terminate=*/true,
                                   [](double dx) { return dx / 0.008 + 1.0 - 1e-3 * (0.09 + 0.25 + 0.81); });
}

TEST(HopperReward, ControlCostUsesTheUnclippedAction) {
  // MuJoCo clamps ctrl to ±1, so (2, ·, ·) and (1, ·, ·) move the hopper identically; only the cost differs.
  expect_control_cost_uses_unclipped_action("Hopper-v2", kHopperQpos0, kZeroQvel, {1.0, -0.5, -1.0}, {2.0, -0.5, -3.0},
                                            1e-3 * ((4.0 + 0.25 + 9.0) - (1.0 + 0.25 + 1.0)));
}

TEST(HopperReward, AliveBonusIsPaidOnTheTerminalStep) {
  auto env = hopper_at(with(kInAir, 2, 0.5), kZeroQvel);  // torso tilted past 0.2 rad
  const double x_before = env->data()->qpos[0];
  Obs obs;
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_NEAR(r.reward - (env->data()->qpos[0] - x_before) / 0.008, 1.0, 1e-12);
}

TEST(HopperTermination, HeightMustExceedPointSeven) {
  EXPECT_FALSE(healthy_at(with(kHopperQpos0, 1, 0.7)));
  EXPECT_FALSE(healthy_at(with(kHopperQpos0, 1, 0.5)));
  EXPECT_TRUE(healthy_at(with(kHopperQpos0, 1, 0.71)));
  EXPECT_TRUE(healthy_at(with(kHopperQpos0, 1, 150.0))) << "height is bounded below only";
}

TEST(HopperTermination, AngleMustBeStrictlyInsidePointTwo) {
  EXPECT_FALSE(healthy_at(with(kHopperQpos0, 2, 0.2)));
  EXPECT_FALSE(healthy_at(with(kHopperQpos0, 2, -0.2)));
  EXPECT_TRUE(healthy_at(with(kHopperQpos0, 2, 0.199)));
  EXPECT_TRUE(healthy_at(with(kHopperQpos0, 2, -0.199)));
}

TEST(HopperTermination, StateRangeCoversJointsAndEveryVelocityUnclipped) {
  for (int i = 3; i < 6; ++i) {
    EXPECT_FALSE(healthy_at(with(kHopperQpos0, i, 100.0))) << "qpos[" << i << "]";
    EXPECT_FALSE(healthy_at(with(kHopperQpos0, i, -100.0))) << "qpos[" << i << "]";
    EXPECT_TRUE(healthy_at(with(kHopperQpos0, i, 99.9))) << "qpos[" << i << "]";
  }
  for (int i = 0; i < 6; ++i) {
    EXPECT_FALSE(healthy_at(kHopperQpos0, with(kZeroQvel, i, 100.0))) << "qvel[" << i << "]";
    EXPECT_FALSE(healthy_at(kHopperQpos0, with(kZeroQvel, i, -100.0))) << "qvel[" << i << "]";
    EXPECT_TRUE(healthy_at(kHopperQpos0, with(kZeroQvel, i, -99.9))) << "qvel[" << i << "]";
  }
  EXPECT_TRUE(healthy_at(with(kHopperQpos0, 0, 500.0))) << "x is not range-checked";
}

TEST(HopperTermination, NonFiniteStateIsUnhealthy) {
  for (int i = 0; i < 6; ++i) {
    EXPECT_FALSE(healthy_at(with(kHopperQpos0, i, kNaN))) << "qpos[" << i << "]";
    EXPECT_FALSE(healthy_at(kHopperQpos0, with(kZeroQvel, i, kNaN))) << "qvel[" << i << "]";
  }
  EXPECT_FALSE(healthy_at(with(kHopperQpos0, 0, kInf))) << "x must be finite even though it is not range-checked";
  EXPECT_FALSE(healthy_at(with(kHopperQpos0, 1, kInf)));
}

TEST(HopperTermination, StepTerminatesOnUnhealthyState) {
  Obs obs;
  EXPECT_TRUE(hopper_at(with(kInAir, 1, 0.65), kZeroQvel)->step(kZeroAction, obs).terminated);
  EXPECT_TRUE(hopper_at(kInAir, with(kZeroQvel, 4, 150.0))->step(kZeroAction, obs).terminated);
  EXPECT_FALSE(hopper_at(kInAir, kZeroQvel)->step(kZeroAction, obs).terminated);
}

TEST(HopperTermination, DivergedPhysicsTerminatesWithZeroReward) {
  // MuJoCo resets the data when it meets a NaN state; the env must end the episode, not carry on from qpos0.
  auto env = hopper_at(kInAir, with(kZeroQvel, 3, kNaN));
  Obs obs;
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, 0.0);
  for (double v : obs) EXPECT_TRUE(std::isfinite(v));
}

TEST(HopperTimeLimit, TruncatesAtExactlyStep1000) {
  Rng rng(1);
  expect_truncation_at_step_1000(*hopper_at(kHopperQpos0, kZeroQvel), kHopperQpos0, kZeroQvel, rng);
}

TEST(HopperTimeLimit, TerminationOnTheLastStepIsNotTruncation) {
  expect_termination_on_step_1000_is_not_truncation(*hopper_at(kHopperQpos0, kZeroQvel), kHopperQpos0, kZeroQvel,
                                                    with(kInAir, 2, -0.5));
}

TEST(HopperTimeLimit, StepAfterTerminationThrows) {
  auto env = hopper_at(with(kInAir, 2, 0.5), kZeroQvel);
  Obs obs;
  ASSERT_TRUE(env->step(kZeroAction, obs).terminated);
  EXPECT_THROW(env->step(kZeroAction, obs), std::logic_error);
}

TEST(HopperReset, ZeroNoiseStartsExactlyAtQpos0) {
  auto env = make_hopper(testing::noise_options(0));
  Rng rng(123);
  Obs obs;
  env->reset(rng, obs);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(env->data()->qpos[i], kHopperQpos0[i]) << i;
    EXPECT_EQ(env->data()->qvel[i], 0.0) << i;
  }
  const Obs expected = {1.25, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(obs, expected);
}

// Every qpos and qvel entry gets its own U(±scale) draw: within the bound, and using most of it.
void expect_uniform_noise(double scale, double configured) {
  auto env = make_hopper(testing::noise_options(configured));
  Rng rng(5);
  Obs obs;
  std::array<double, 12> max_dev{};
  for (int k = 0; k < 200; ++k) {
    env->reset(rng, obs);
    const mjData* d = env->data();
    for (int i = 0; i < 6; ++i) {
      const double dq = d->qpos[i] - kHopperQpos0[i];
      ASSERT_LE(std::abs(dq), scale + 1e-12) << "qpos[" << i << "]";
      ASSERT_LE(std::abs(d->qvel[i]), scale) << "qvel[" << i << "]";
      max_dev[i] = std::max(max_dev[i], std::abs(dq));
      max_dev[6 + i] = std::max(max_dev[6 + i], std::abs(d->qvel[i]));
    }
    EXPECT_EQ(obs[0], d->qpos[1]);
    EXPECT_EQ(obs[5], d->qvel[0]);
  }
  for (int i = 0; i < 12; ++i) EXPECT_GT(max_dev[i], 0.9 * scale) << "state entry " << i;
}

TEST(HopperReset, DefaultNoiseIsUniformFiveThousandths) { expect_uniform_noise(0.005, -1); }

TEST(HopperReset, NoiseScaleOption) { expect_uniform_noise(0.1, 0.1); }

std::vector<double> rollout(uint64_t reset_seed, uint64_t action_seed, int steps) {
  auto env = make_env("Hopper-v2");
  Rng rng(reset_seed), actions(action_seed);
  Obs obs;
  std::array<double, 3> a;
  std::vector<double> trace;
  env->reset(rng, obs);
  trace.insert(trace.end(), obs.begin(), obs.end());
  for (int t = 0; t < steps; ++t) {
    for (double& x : a) x = actions.uniform(-1, 1);
    const StepResult r = env->step(a, obs);
    trace.insert(trace.end(), obs.begin(), obs.end());
    trace.push_back(r.reward);
    if (r.terminated || r.truncated) env->reset(rng, obs);
  }
  return trace;
}

TEST(HopperDeterminism, SameSeedGivesBitwiseIdenticalTrajectory) {
  const std::vector<double> a = rollout(42, 7, 1000);
  const std::vector<double> b = rollout(42, 7, 1000);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

TEST(HopperDeterminism, DifferentSeedGivesDifferentStart) {
  auto env = make_env("Hopper-v2");
  Rng r1(1), r2(2);
  Obs o1, o2;
  env->reset(r1, o1);
  env->reset(r2, o2);
  EXPECT_NE(o1, o2);
  EXPECT_NE(rollout(1, 7, 100), rollout(2, 7, 100));
}

TEST(HopperRobustness, TenThousandRandomStepsStayFinite) {
  auto env = make_env("Hopper-v2");
  Rng rng(9);
  Obs obs;
  std::array<double, 3> a;
  env->reset(rng, obs);
  int episodes = 0;
  for (int t = 0; t < 10000; ++t) {
    // Half the steps use actions beyond the ctrlrange, which MuJoCo clamps.
    const double bound = t % 2 == 0 ? 1.0 : 5.0;
    for (double& x : a) x = rng.uniform(-bound, bound);
    const StepResult r = env->step(a, obs);
    ASSERT_TRUE(std::isfinite(r.reward)) << "step " << t;
    for (double v : obs) ASSERT_TRUE(std::isfinite(v)) << "step " << t;
    if (r.terminated || r.truncated) {
      env->reset(rng, obs);
      ++episodes;
    }
  }
  EXPECT_GT(episodes, 10) << "random actions should make the hopper fall regularly";
}

TEST(HopperContactForces, FlagFillsCfrcExtWithoutChangingTheTask) {
  auto plain = make_hopper();
  EnvOptions options;
  options.contact_forces = true;
  auto with_forces = make_hopper(options);
  Rng r1(4), r2(4);
  Obs o1, o2;
  plain->reset(r1, o1);
  with_forces->reset(r2, o2);
  double force_plain = 0, force_flag = 0;
  for (int t = 0; t < 40; ++t) {
    const StepResult s1 = plain->step(kZeroAction, o1);
    const StepResult s2 = with_forces->step(kZeroAction, o2);
    ASSERT_EQ(std::memcmp(o1.data(), o2.data(), sizeof o1), 0) << "step " << t;
    ASSERT_EQ(s1.reward, s2.reward);
    for (int i = 0; i < 6 * plain->model()->nbody; ++i) {
      force_plain += std::abs(plain->data()->cfrc_ext[i]);
      force_flag += std::abs(with_forces->data()->cfrc_ext[i]);
    }
    if (s1.terminated) break;
  }
  EXPECT_EQ(force_plain, 0.0);
  EXPECT_GT(force_flag, 0.0) << "the hopper lands within 40 steps, so contacts carry force";
}

}  // namespace
}  // namespace es::env
