// Ant-v2: the compiled ant.xml against the Gym model numbers (benchmark-facts §1.3), and the task's observation
// layout, reward terms and termination thresholds on chosen states (§1.2).

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::contact_options;
using testing::env_at;
using testing::id_of;
using testing::kDeg;
using testing::make_mujoco_env;
using testing::with;

constexpr const char* kId = "Ant-v2";
using Obs = std::array<double, 111>;
const std::vector<double> kQpos0 = {0, 0, 0.75, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
const std::vector<double> kZeroQvel(14, 0.0);
const std::vector<double> kZeroAction(8, 0.0);

bool healthy_at(const std::vector<double>& qpos, const std::vector<double>& qvel = kZeroQvel) {
  return env_at(kId, qpos, qvel)->healthy();
}

TEST(AntModel, DimensionsAndMasses) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_EQ(m->nq, 15);
  EXPECT_EQ(m->nv, 14);
  EXPECT_EQ(m->nu, 8);
  EXPECT_EQ(m->nbody, 14);
  EXPECT_EQ(m->njnt, 9);
  EXPECT_EQ(m->ngeom, 14);
  EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, "torso")], 0.32725, 1e-5);
  for (const char* leg : {"front_left_leg", "front_right_leg", "back_leg", "right_back_leg"}) {
    const int upper = id_of(m, mjOBJ_BODY, leg);
    EXPECT_EQ(m->body_parentid[upper], id_of(m, mjOBJ_BODY, "torso")) << leg;
    const int aux = upper + 1, foot = upper + 2;
    EXPECT_EQ(m->body_parentid[aux], upper) << leg;
    EXPECT_EQ(m->body_parentid[foot], aux) << leg;
    EXPECT_NEAR(m->body_mass[upper], 0.039158, 1e-6) << leg;
    EXPECT_NEAR(m->body_mass[aux], 0.039158, 1e-6) << leg;
    EXPECT_NEAR(m->body_mass[foot], 0.067592, 1e-6) << leg;
  }
  EXPECT_NEAR(mj_getTotalmass(m), 0.91088, 1e-5);
  for (int i = 0; i < 15; ++i) EXPECT_DOUBLE_EQ(m->qpos0[i], kQpos0[i]) << i;
}

TEST(AntModel, TimingAndSolver) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.solver, mjSOL_NEWTON);
  EXPECT_EQ(m->opt.iterations, 100);
  EXPECT_DOUBLE_EQ(env->spec().dt, 0.05);
}

TEST(AntModel, JointsInQposOrder) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_EQ(m->jnt_type[0], mjJNT_FREE);
  EXPECT_EQ(m->dof_armature[0], 0.0);
  EXPECT_EQ(m->dof_damping[0], 0.0);
  struct Hinge {
    const char* name;
    double ax, ay, lo, hi;
  };
  const double r = std::sqrt(0.5);
  const Hinge hinges[] = {{"hip_1", 0, 0, -30, 30},   {"ankle_1", -r, r, 30, 70}, {"hip_2", 0, 0, -30, 30},
                          {"ankle_2", r, r, -70, -30}, {"hip_3", 0, 0, -30, 30},  {"ankle_3", -r, r, -70, -30},
                          {"hip_4", 0, 0, -30, 30},   {"ankle_4", r, r, 30, 70}};
  for (int i = 0; i < 8; ++i) {
    const Hinge& h = hinges[i];
    const int j = id_of(m, mjOBJ_JOINT, h.name);
    EXPECT_EQ(m->jnt_qposadr[j], 7 + i) << h.name;
    EXPECT_EQ(m->jnt_limited[j], 1) << h.name;
    EXPECT_NEAR(m->jnt_range[2 * j], h.lo * kDeg, 1e-12) << h.name;
    EXPECT_NEAR(m->jnt_range[2 * j + 1], h.hi * kDeg, 1e-12) << h.name;
    const bool hip = h.ax == 0;
    EXPECT_NEAR(m->jnt_axis[3 * j], h.ax, 1e-12) << h.name;
    EXPECT_NEAR(m->jnt_axis[3 * j + 1], h.ay, 1e-12) << h.name;
    EXPECT_NEAR(m->jnt_axis[3 * j + 2], hip ? 1.0 : 0.0, 1e-12) << h.name;
    EXPECT_DOUBLE_EQ(m->dof_armature[m->jnt_dofadr[j]], 1.0) << h.name;
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[j]], 1.0) << h.name;
  }
}

TEST(AntModel, ActuatorsInGymOrderNotJointOrder) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  const char* joints[] = {"hip_4", "ankle_4", "hip_1", "ankle_1", "hip_2", "ankle_2", "hip_3", "ankle_3"};
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(m->actuator_trnid[2 * i], id_of(m, mjOBJ_JOINT, joints[i])) << "actuator " << i;
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 150.0) << i;
    EXPECT_EQ(m->actuator_ctrllimited[i], 1) << i;
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i], -1.0) << i;
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i + 1], 1.0) << i;
  }
}

TEST(AntModel, Geoms) {
  auto env = env_at(kId, kQpos0, kZeroQvel);
  const mjModel* m = env->model();
  const int floor = id_of(m, mjOBJ_GEOM, "floor");
  const int torso = id_of(m, mjOBJ_GEOM, "torso_geom");
  for (int g = 0; g < m->ngeom; ++g) {
    EXPECT_EQ(m->geom_conaffinity[g], g == floor ? 1 : 0) << g;
    EXPECT_EQ(m->geom_condim[g], 3) << g;
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g], 1.0) << g;
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g + 1], 0.5) << g;
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g + 2], 0.5) << g;
    EXPECT_DOUBLE_EQ(m->geom_margin[g], 0.01) << g;
    if (g == floor) continue;
    EXPECT_NEAR(m->geom_size[3 * g], g == torso ? 0.25 : 0.08, 1e-12) << g;
    EXPECT_EQ(m->geom_type[g], g == torso ? mjGEOM_SPHERE : mjGEOM_CAPSULE) << g;
  }
  // The front-left ankle capsule ends 0.8·√2 from the torso centre along (1, 1) at rest.
  const int ankle = id_of(m, mjOBJ_GEOM, "left_ankle_geom");
  EXPECT_NEAR(env->data()->geom_xpos[3 * ankle], 0.6, 1e-12);
  EXPECT_NEAR(env->data()->geom_xpos[3 * ankle + 1], 0.6, 1e-12);
  EXPECT_NEAR(env->data()->geom_xpos[3 * ankle + 2], 0.75, 1e-12);
  EXPECT_NEAR(m->geom_size[3 * ankle + 1], 0.2 * std::sqrt(2.0), 1e-12);
}

TEST(AntObservation, LayoutIsQposFromZThenQvelThenContactForces) {
  std::vector<double> qpos(15), qvel(14);
  for (int i = 0; i < 15; ++i) qpos[i] = 0.01 * (i + 1);
  // A unit quaternion: set_state's mj_forward would normalize any other in place.
  qpos[3] = 0.5;
  qpos[4] = -0.5;
  qpos[5] = 0.5;
  qpos[6] = 0.5;
  for (int i = 0; i < 14; ++i) qvel[i] = -0.1 * (i + 1);
  auto env = env_at(kId, qpos, qvel);
  Obs obs;
  env->observe(obs);
  for (int i = 0; i < 13; ++i) EXPECT_EQ(obs[i], qpos[2 + i]) << "obs[" << i << "]";
  for (int i = 0; i < 14; ++i) EXPECT_EQ(obs[13 + i], qvel[i]) << "obs[" << 13 + i << "]";
  for (int i = 27; i < 111; ++i) EXPECT_EQ(obs[i], 0.0) << "obs[" << i << "]";
}

TEST(AntObservation, ContactSliceIsClippedCfrcExtOfEveryBody) {
  auto env = env_at(kId, kQpos0, kZeroQvel, contact_options(true));
  Obs obs;
  bool clipped = false, inside = false;
  for (int t = 0; t < 40; ++t) {
    env->step(std::vector(8, 0.5), obs);
    const mjData* d = env->data();
    for (int i = 0; i < 84; ++i) {
      ASSERT_EQ(obs[27 + i], std::clamp(d->cfrc_ext[i], -1.0, 1.0)) << "step " << t << " entry " << i;
      clipped |= std::abs(d->cfrc_ext[i]) > 1.0;
      inside |= d->cfrc_ext[i] != 0.0 && std::abs(d->cfrc_ext[i]) < 1.0;
    }
    for (int i = 0; i < 6; ++i) ASSERT_EQ(obs[27 + i], 0.0) << "the world body's entries";
  }
  EXPECT_TRUE(clipped) << "the test should exercise the clip";
  EXPECT_TRUE(inside);
}

TEST(AntReward, ForwardTermUsesTheTorsoXposAsMjStepLeftIt) {
  auto env = make_mujoco_env(kId);
  const int torso = id_of(env->model(), mjOBJ_BODY, "torso");
  Rng rng(3), actions(4);
  Obs obs;
  env->reset(rng, obs);
  std::vector<double> a(8);
  double lag_effect = 0.0;
  for (int t = 0; t < 100; ++t) {
    double control = 0.0;
    for (double& x : a) {
      x = actions.uniform(-1.5, 1.5);  // beyond the ctrlrange: the cost uses the unclipped value
      control += x * x;
    }
    const double xpos_before = env->data()->xpos[3 * torso], qpos_before = env->data()->qpos[0];
    const StepResult r = env->step(a, obs);
    const double xpos_after = env->data()->xpos[3 * torso], qpos_after = env->data()->qpos[0];
    ASSERT_NEAR(r.reward, (xpos_after - xpos_before) / 0.05 - 0.5 * control + 1.0, 1e-9) << "step " << t;
    lag_effect = std::max(lag_effect, std::abs((xpos_after - xpos_before) - (qpos_after - qpos_before)) / 0.05);
    if (r.terminated) break;
  }
  // Were the reward recomputed from an mj_forward'ed state (xpos = qpos[0:3]), the test above would fail.
  EXPECT_GT(lag_effect, 1e-6);
}

TEST(AntReward, ContactCostIsOnClippedForcesWithTheFlag) {
  auto plain = env_at(kId, kQpos0, kZeroQvel);
  auto flagged = env_at(kId, kQpos0, kZeroQvel, contact_options(true));
  Obs o1, o2;
  double max_cost = 0.0;
  for (int t = 0; t < 40; ++t) {
    const StepResult r1 = plain->step(kZeroAction, o1);
    const StepResult r2 = flagged->step(kZeroAction, o2);
    double sum = 0.0;
    for (int i = 27; i < 111; ++i) sum += o2[i] * o2[i];
    ASSERT_NEAR(r1.reward - r2.reward, 0.5e-3 * sum, 1e-12) << "step " << t;
    max_cost = std::max(max_cost, 0.5e-3 * sum);
  }
  EXPECT_GT(max_cost, 0.0);
}

TEST(AntTermination, HeightInclusiveBetweenPointTwoAndOne) {
  EXPECT_TRUE(healthy_at(with(kQpos0, 2, 0.2)));
  EXPECT_FALSE(healthy_at(with(kQpos0, 2, 0.1999)));
  EXPECT_TRUE(healthy_at(with(kQpos0, 2, 1.0)));
  EXPECT_FALSE(healthy_at(with(kQpos0, 2, 1.0001)));
  EXPECT_TRUE(healthy_at(with(kQpos0, 0, -1e6), std::vector<double>(14, 1e3))) << "no range check besides z";
}

TEST(AntTermination, NonFiniteStateIsUnhealthy) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 15; ++i) EXPECT_FALSE(healthy_at(with(kQpos0, i, kNaN))) << "qpos[" << i << "]";
  for (int i = 0; i < 14; ++i) EXPECT_FALSE(healthy_at(kQpos0, with(kZeroQvel, i, kInf))) << "qvel[" << i << "]";
}

TEST(AntTermination, AliveBonusIsPaidOnTheTerminalStep) {
  auto env = env_at(kId, with(kQpos0, 2, 1.05), kZeroQvel);
  const int torso = id_of(env->model(), mjOBJ_BODY, "torso");
  const double x_before = env->data()->xpos[3 * torso];
  Obs obs;
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_NEAR(r.reward, (env->data()->xpos[3 * torso] - x_before) / 0.05 + 1.0, 1e-12);
}

}  // namespace
}  // namespace es::env
