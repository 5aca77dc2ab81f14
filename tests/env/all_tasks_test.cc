// What every task shares, checked on each v2 task against benchmark-facts §1.1–1.2: the spec, the reset from qpos0
// and its noise, determinism, finiteness under random actions, the time limit, and what contact_forces changes.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::contact_options;
using testing::expect_termination_on_step_1000_is_not_truncation;
using testing::expect_truncation_at_step_1000;
using testing::make_mujoco_env;
using testing::noise_options;
using testing::qpos0_of;

double ant_contact_cost(const mjModel* m, const mjData* d) {
  double sum = 0.0;
  for (int i = 0; i < 6 * m->nbody; ++i) sum += std::pow(std::clamp(d->cfrc_ext[i], -1.0, 1.0), 2);
  return 0.5e-3 * sum;
}

double humanoid_impact_cost(const mjModel* m, const mjData* d) {
  double sum = 0.0;
  for (int i = 0; i < 6 * m->nbody; ++i) sum += d->cfrc_ext[i] * d->cfrc_ext[i];
  return std::min(0.5e-6 * sum, 10.0);
}

struct TaskFacts {
  const char* id;
  int obs_dim, act_dim, frame_skip;
  double timestep, action_bound, reset_noise;
  bool normal_qvel_noise;  // else U(±noise)
  int cfrc_offset;         // where obs has clip(cfrc_ext) or cfrc_ext (84 entries); -1: not observed
  // reward without contact_forces − reward with it, from the flagged env; nullptr: the flag leaves reward alone.
  double (*contact_cost)(const mjModel*, const mjData*);
  // Setting qpos[unhealthy_index] = unhealthy_value at qpos0 terminates the next step; -1: never terminates.
  int unhealthy_index;
  double unhealthy_value;
};

void PrintTo(const TaskFacts& f, std::ostream* os) { *os << f.id; }

const TaskFacts kTasks[] = {
    {"Hopper-v2", 11, 3, 4, 0.002, 1.0, 5e-3, false, -1, nullptr, 2, 0.5},
    {"Walker2d-v2", 17, 6, 4, 0.002, 1.0, 5e-3, false, -1, nullptr, 2, 1.5},
    {"HalfCheetah-v2", 17, 6, 5, 0.01, 1.0, 0.1, true, -1, nullptr, -1, 0.0},
    {"Ant-v2", 111, 8, 5, 0.01, 1.0, 0.1, true, 27, ant_contact_cost, 2, 1.5},
    {"Humanoid-v2", 376, 17, 5, 0.003, 0.4, 1e-2, false, 292, humanoid_impact_cost, 2, 2.5},
    {"HumanoidStandup-v2", 376, 17, 5, 0.003, 0.4, 1e-2, false, 292, humanoid_impact_cost, -1, 0.0},
};

class AllTasks : public ::testing::TestWithParam<TaskFacts> {
 protected:
  const TaskFacts& facts() const { return GetParam(); }
};

INSTANTIATE_TEST_SUITE_P(Gym, AllTasks, ::testing::ValuesIn(kTasks),
                         [](const auto& info) {
                           std::string name = info.param.id;
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST_P(AllTasks, SpecMatchesTheSheet) {
  auto env = make_mujoco_env(facts().id);
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.id, facts().id);
  EXPECT_EQ(spec.obs_dim, facts().obs_dim);
  EXPECT_EQ(spec.act_dim, facts().act_dim);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(env->frame_skip(), facts().frame_skip);
  EXPECT_DOUBLE_EQ(env->model()->opt.timestep, facts().timestep);
  EXPECT_DOUBLE_EQ(spec.dt, facts().timestep * facts().frame_skip);
  EXPECT_DOUBLE_EQ(env->reset_noise_scale(), facts().reset_noise);
  EXPECT_EQ(spec.action_low, std::vector<double>(facts().act_dim, -facts().action_bound));
  EXPECT_EQ(spec.action_high, std::vector<double>(facts().act_dim, facts().action_bound));
  EXPECT_DOUBLE_EQ(env->model()->opt.gravity[2], -9.81);
}

TEST_P(AllTasks, ZeroNoiseResetIsQpos0AtRest) {
  auto env = make_mujoco_env(facts().id, noise_options(0));
  Rng rng(99);
  std::vector<double> obs(facts().obs_dim), expected(facts().obs_dim);
  env->reset(rng, obs);
  const mjModel* m = env->model();
  for (int i = 0; i < m->nq; ++i) EXPECT_EQ(env->data()->qpos[i], m->qpos0[i]) << "qpos[" << i << "]";
  for (int i = 0; i < m->nv; ++i) EXPECT_EQ(env->data()->qvel[i], 0.0) << "qvel[" << i << "]";
  EXPECT_EQ(env->elapsed_steps(), 0);

  auto fresh = make_mujoco_env(facts().id);
  fresh->set_state(qpos0_of(*fresh), std::vector<double>(m->nv, 0.0));
  fresh->observe(expected);
  EXPECT_EQ(obs, expected);
}

TEST_P(AllTasks, ResetNoiseHasTheTasksKindAndScale) {
  auto env = make_mujoco_env(facts().id);
  const mjModel* m = env->model();
  const double s = facts().reset_noise;
  Rng rng(5);
  std::vector<double> obs(facts().obs_dim), max_qpos_dev(m->nq, 0.0), max_qvel(m->nv, 0.0);
  double qvel_sum_sq = 0.0;
  int draws = 0;
  // Ant's and Humanoid's free joint: its quaternion, qpos[3:7], also gets the noise, and then mj_forward (as in
  // Gym's set_state) normalizes it in place on MuJoCo 2.2.2, which can stretch an entry to s / (1 − s).
  const bool free_joint = m->jnt_type[0] == mjJNT_FREE;
  const auto in_quaternion = [&](int i) { return free_joint && i >= 3 && i < 7; };
  for (int k = 0; k < 200; ++k) {
    env->reset(rng, obs);
    const mjData* d = env->data();
    for (int i = 0; i < m->nq; ++i) {
      const double dev = std::abs(d->qpos[i] - m->qpos0[i]);
      ASSERT_LE(dev, in_quaternion(i) ? s / (1 - s) : s * (1 + 1e-12)) << "qpos[" << i << "]";
      max_qpos_dev[i] = std::max(max_qpos_dev[i], dev);
    }
    if (free_joint) {
      double norm_sq = 0.0;
      for (int i = 3; i < 7; ++i) norm_sq += d->qpos[i] * d->qpos[i];
      ASSERT_NEAR(norm_sq, 1.0, 1e-12);
    }
    for (int i = 0; i < m->nv; ++i) {
      max_qvel[i] = std::max(max_qvel[i], std::abs(d->qvel[i]));
      qvel_sum_sq += d->qvel[i] * d->qvel[i];
      ++draws;
    }
  }
  for (int i = 0; i < m->nq; ++i) {
    // The normalized quaternion's w stays within O(s²) of 1.
    if (!(free_joint && i == 3)) {
      EXPECT_GT(max_qpos_dev[i], 0.9 * s) << "qpos[" << i << "]";
    }
  }
  const double rms = std::sqrt(qvel_sum_sq / draws);
  if (facts().normal_qvel_noise) {
    // s·N(0, 1): the rms is s, and some draws land beyond 2s (4.6% of them).
    EXPECT_NEAR(rms, s, 0.1 * s);
    EXPECT_GT(*std::max_element(max_qvel.begin(), max_qvel.end()), 2 * s);
  } else {
    // U(±s): never beyond s, and its rms is s/√3.
    for (int i = 0; i < m->nv; ++i) {
      EXPECT_LE(max_qvel[i], s) << "qvel[" << i << "]";
      EXPECT_GT(max_qvel[i], 0.9 * s) << "qvel[" << i << "]";
    }
    EXPECT_NEAR(rms, s / std::sqrt(3.0), 0.1 * s);
  }
}

// Observations and rewards of an episode stream with resets, under seeded uniform actions scaled by action_scale.
std::vector<double> rollout(const TaskFacts& f, uint64_t reset_seed, uint64_t action_seed, int steps,
                            double action_scale = 1.0) {
  auto env = make_env(f.id);
  Rng rng(reset_seed), actions(action_seed);
  std::vector<double> obs(f.obs_dim), a(f.act_dim), trace;
  env->reset(rng, obs);
  trace.insert(trace.end(), obs.begin(), obs.end());
  for (int t = 0; t < steps; ++t) {
    const double bound = action_scale * f.action_bound;
    for (double& x : a) x = actions.uniform(-bound, bound);
    const StepResult r = env->step(a, obs);
    trace.insert(trace.end(), obs.begin(), obs.end());
    trace.push_back(r.reward);
    trace.push_back(r.terminated);
    if (r.terminated || r.truncated) env->reset(rng, obs);
  }
  return trace;
}

TEST_P(AllTasks, SameSeedGivesBitwiseIdenticalEpisodes) {
  const std::vector<double> a = rollout(facts(), 42, 7, 300);
  const std::vector<double> b = rollout(facts(), 42, 7, 300);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  EXPECT_NE(rollout(facts(), 43, 7, 0), rollout(facts(), 42, 7, 0)) << "the reset seed must matter";
}

TEST_P(AllTasks, TenThousandRandomStepsStayFinite) {
  auto env = make_env(facts().id);
  Rng rng(9);
  std::vector<double> obs(facts().obs_dim), a(facts().act_dim);
  env->reset(rng, obs);
  int episodes = 0;
  for (int t = 0; t < 10000; ++t) {
    // Every other step the actions go 5x beyond the ctrlrange, which MuJoCo clamps (the control cost does not).
    const double bound = (t % 2 == 0 ? 1.0 : 5.0) * facts().action_bound;
    for (double& x : a) x = rng.uniform(-bound, bound);
    const StepResult r = env->step(a, obs);
    ASSERT_TRUE(std::isfinite(r.reward)) << "step " << t;
    for (int i = 0; i < facts().obs_dim; ++i) ASSERT_TRUE(std::isfinite(obs[i])) << "step " << t << " obs " << i;
    if (r.terminated || r.truncated) {
      env->reset(rng, obs);
      ++episodes;
    }
  }
  EXPECT_GE(episodes, 9) << "at least the time limit ends episodes";
}

TEST_P(AllTasks, TruncatesAtExactlyStep1000) {
  auto env = make_mujoco_env(facts().id, noise_options(0));
  std::vector<double> obs(facts().obs_dim);
  Rng rng(1);
  env->reset(rng, obs);
  expect_truncation_at_step_1000(*env, qpos0_of(*env), std::vector<double>(env->model()->nv, 0.0), rng);
}

TEST_P(AllTasks, TerminationOnStep1000IsNotTruncation) {
  if (facts().unhealthy_index < 0) GTEST_SKIP() << facts().id << " never terminates";
  auto env = make_mujoco_env(facts().id, noise_options(0));
  const std::vector<double> qpos0 = qpos0_of(*env), qvel0(env->model()->nv, 0.0), zero(facts().act_dim, 0.0);
  std::vector<double> obs(facts().obs_dim);
  Rng rng(1);
  env->reset(rng, obs);
  ASSERT_NO_FATAL_FAILURE(expect_termination_on_step_1000_is_not_truncation(
      *env, qpos0, qvel0, testing::with(qpos0, facts().unhealthy_index, facts().unhealthy_value)));
  EXPECT_THROW(env->step(zero, obs), std::logic_error);
}

TEST_P(AllTasks, ContactForcesChangeOnlyTheContactTerms) {
  auto plain = make_mujoco_env(facts().id);
  auto flagged = make_mujoco_env(facts().id, contact_options(true));
  const int n = facts().obs_dim;
  const int slice_begin = facts().cfrc_offset < 0 ? n : facts().cfrc_offset;
  const int slice_end = facts().cfrc_offset < 0 ? n : facts().cfrc_offset + 84;
  Rng r1(4), r2(4), actions(8);
  std::vector<double> o1(n), o2(n), a(facts().act_dim);
  plain->reset(r1, o1);
  flagged->reset(r2, o2);
  ASSERT_EQ(o1, o2) << "no contact forces at reset in either mode (v4 does not compute them there either)";
  double flagged_force = 0.0, flagged_slice = 0.0, max_cost = 0.0;
  for (int t = 0; t < 200; ++t) {
    for (double& x : a) x = actions.uniform(-facts().action_bound, facts().action_bound);
    const StepResult s1 = plain->step(a, o1);
    const StepResult s2 = flagged->step(a, o2);
    // The flag only adds mj_rnePostConstraint after the substeps, which feeds nothing back into the dynamics.
    ASSERT_EQ(std::memcmp(o1.data(), o2.data(), slice_begin * sizeof(double)), 0) << "step " << t;
    ASSERT_EQ(std::memcmp(o1.data() + slice_end, o2.data() + slice_end, (n - slice_end) * sizeof(double)), 0);
    for (int i = slice_begin; i < slice_end; ++i) {
      ASSERT_EQ(o1[i], 0.0) << "step " << t << " obs " << i;
      flagged_slice += std::abs(o2[i]);
    }
    for (int i = 0; i < 6 * plain->model()->nbody; ++i) {
      ASSERT_EQ(plain->data()->cfrc_ext[i], 0.0) << "MuJoCo 2.x leaves cfrc_ext unset without the flag";
      flagged_force += std::abs(flagged->data()->cfrc_ext[i]);
    }
    if (facts().contact_cost == nullptr) {
      ASSERT_EQ(s1.reward, s2.reward) << "step " << t;
    } else {
      const double cost = facts().contact_cost(flagged->model(), flagged->data());
      ASSERT_NEAR(s1.reward - s2.reward, cost, 1e-9 * std::max(1.0, std::abs(s1.reward))) << "step " << t;
      max_cost = std::max(max_cost, cost);
    }
    ASSERT_EQ(s1.terminated, s2.terminated);
    if (s1.terminated || s1.truncated) {
      plain->reset(r1, o1);
      flagged->reset(r2, o2);
    }
  }
  EXPECT_GT(flagged_force, 0.0) << "the body touches the floor within 200 steps, so the flag must show forces";
  if (facts().cfrc_offset >= 0) {
    EXPECT_GT(flagged_slice, 0.0) << "the observed contact slice must show them";
  }
  if (facts().contact_cost != nullptr) {
    EXPECT_GT(max_cost, 0.0);
  }
}

}  // namespace
}  // namespace es::env
