// Walker2d-v2: the compiled walker2d.xml against the Gym model numbers (benchmark-facts §1.3), and the task's
// observation layout, reward terms and termination thresholds on chosen states (§1.2).

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <vector>

#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::env_at;
using testing::expect_control_cost_uses_unclipped_action;
using testing::expect_reward_formula_on_contact;
using testing::id_of;
using testing::kDeg;
using testing::make_mujoco_env;
using testing::sum_of_squares;
using testing::with;

constexpr const char* kId = "Walker2d-v2";
using Obs = std::array<double, 17>;
const std::vector<double> kQpos0 = {0, 1.25, 0, 0, 0, 0, 0, 0, 0};
const std::vector<double> kZeroQvel(9, 0.0);
// Feet 0.29 m above the floor: nothing touches anything for a step.
const std::vector<double> kInAir = with(kQpos0, 1, 1.5);
const std::vector<double> kZeroAction(6, 0.0);

bool healthy_at(const std::vector<double>& qpos, const std::vector<double>& qvel = kZeroQvel) {
  return env_at(kId, qpos, qvel)->healthy();
}

TEST(Walker2dModel, DimensionsAndMasses) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->nbody, 8);
  EXPECT_EQ(m->njnt, 9);
  EXPECT_EQ(m->ngeom, 8);
  EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, "torso")], 3.6652, 1e-4);
  for (const char* side : {"", "_left"}) {
    const std::string s(side);
    EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, ("thigh" + s).c_str())], 4.0579, 1e-4) << side;
    EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, ("leg" + s).c_str())], 2.7814, 1e-4) << side;
    EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, ("foot" + s).c_str())], 3.1667, 1e-4) << side;
  }
  EXPECT_NEAR(mj_getTotalmass(m), 23.677, 1e-3);
}

TEST(Walker2dModel, TimingAndSolver) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.solver, mjSOL_NEWTON);
  EXPECT_EQ(m->opt.iterations, 100);
  EXPECT_EQ(m->opt.cone, mjCONE_PYRAMIDAL);
  EXPECT_DOUBLE_EQ(env->spec().dt, 0.008);
}

TEST(Walker2dModel, ActuatorsInGymOrder) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  const char* joints[] = {"thigh_joint", "leg_joint", "foot_joint", "thigh_left_joint", "leg_left_joint",
                          "foot_left_joint"};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(m->actuator_trnid[2 * i], id_of(m, mjOBJ_JOINT, joints[i])) << "actuator " << i;
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 100.0) << i;
    EXPECT_EQ(m->actuator_ctrllimited[i], 1) << i;
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i], -1.0) << i;
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i + 1], 1.0) << i;
  }
}

TEST(Walker2dModel, JointsInQposOrder) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  const char* names[] = {"rootx", "rootz", "rooty", "thigh_joint", "leg_joint", "foot_joint",
                         "thigh_left_joint", "leg_left_joint", "foot_left_joint"};
  const double lo[] = {-150, -150, -45, -150, -150, -45};
  const double hi[] = {0, 0, 45, 0, 0, 45};
  for (int j = 0; j < 9; ++j) {
    EXPECT_EQ(id_of(m, mjOBJ_JOINT, names[j]), j);
    EXPECT_EQ(m->jnt_qposadr[j], j);
    const bool root = j < 3;
    EXPECT_EQ(m->jnt_limited[j], root ? 0 : 1) << names[j];
    EXPECT_DOUBLE_EQ(m->dof_armature[j], root ? 0.0 : 0.01) << names[j];
    EXPECT_DOUBLE_EQ(m->dof_damping[j], root ? 0.0 : 0.1) << names[j];
    EXPECT_DOUBLE_EQ(m->jnt_stiffness[j], 0.0) << names[j];
    if (!root) {
      EXPECT_NEAR(m->jnt_range[2 * j], lo[j - 3] * kDeg, 1e-12) << names[j];
      EXPECT_NEAR(m->jnt_range[2 * j + 1], hi[j - 3] * kDeg, 1e-12) << names[j];
      EXPECT_DOUBLE_EQ(m->jnt_axis[3 * j + 1], -1.0) << names[j];
    }
  }
  for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(m->qpos0[i], kQpos0[i]) << i;
}

// Global positions at qpos0, from Gym's global-frame model: both legs coincide.
TEST(Walker2dModel, GlobalGeometryAtRest) {
  auto env = env_at(kId, kQpos0, kZeroQvel);
  const mjModel* m = env->model();
  const mjData* d = env->data();
  auto expect_point = [](const double* p, double x, double z, const std::string& what) {
    EXPECT_NEAR(p[0], x, 1e-12) << what;
    EXPECT_NEAR(p[1], 0.0, 1e-12) << what;
    EXPECT_NEAR(p[2], z, 1e-12) << what;
  };
  expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, "torso"), 0, 1.25, "torso");
  for (const std::string side : {"", "_left"}) {
    expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, ("thigh" + side).c_str()), 0, 1.05, "thigh" + side);
    expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, ("leg" + side).c_str()), 0, 0.35, "leg" + side);
    expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, ("foot" + side).c_str()), 0.2, 0, "foot" + side);
    expect_point(d->xanchor + 3 * id_of(m, mjOBJ_JOINT, ("thigh" + side + "_joint").c_str()), 0, 1.05, "thigh j");
    expect_point(d->xanchor + 3 * id_of(m, mjOBJ_JOINT, ("leg" + side + "_joint").c_str()), 0, 0.6, "leg j");
    expect_point(d->xanchor + 3 * id_of(m, mjOBJ_JOINT, ("foot" + side + "_joint").c_str()), 0, 0.1, "foot j");
    // The foot capsule spans x in [0, 0.2] at height 0.1.
    const int foot = id_of(m, mjOBJ_GEOM, ("foot" + side + "_geom").c_str());
    expect_point(d->geom_xpos + 3 * foot, 0.1, 0.1, "foot geom" + side);
    EXPECT_NEAR(m->geom_size[3 * foot + 1], 0.1, 1e-12);
  }
}

TEST(Walker2dModel, FeetFrictionIsAsymmetric) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * id_of(m, mjOBJ_GEOM, "foot_geom")], 0.9);
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * id_of(m, mjOBJ_GEOM, "foot_left_geom")], 1.9);
  for (const char* g : {"torso_geom", "thigh_geom", "leg_geom", "thigh_left_geom", "leg_left_geom"}) {
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * id_of(m, mjOBJ_GEOM, g)], 0.9) << g;
  }
  const int floor = id_of(m, mjOBJ_GEOM, "floor");
  EXPECT_EQ(m->geom_type[floor], mjGEOM_PLANE);
  for (int g = 0; g < m->ngeom; ++g) {
    EXPECT_EQ(m->geom_contype[g], 1);
    EXPECT_EQ(m->geom_conaffinity[g], g == floor ? 1 : 0) << "only the floor collides with the limbs";
    EXPECT_EQ(m->geom_condim[g], 3);
    EXPECT_DOUBLE_EQ(m->geom_margin[g], 0.0);
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g + 1], 0.1);
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g + 2], 0.1);
  }
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * floor], 0.7);
}

TEST(Walker2dObservation, LayoutIsQposFromHeightThenClippedQvel) {
  const std::vector<double> qpos = {0.3, 1.1, 0.05, -0.2, -0.3, 0.1, -0.4, -0.5, 0.2};
  const std::vector<double> qvel = {1.5, -2.0, 3.0, 12.0, -15.0, 0.5, 10.0, -10.5, 9.5};
  auto env = env_at(kId, qpos, qvel);
  Obs obs;
  env->observe(obs);
  const Obs expected = {1.1,  0.05, -0.2, -0.3,  0.1, -0.4, -0.5,  0.2, 1.5,
                        -2.0, 3.0,  10.0, -10.0, 0.5, 10.0, -10.0, 9.5};
  for (int i = 0; i < 17; ++i) EXPECT_EQ(obs[i], expected[i]) << "obs[" << i << "]";
}

TEST(Walker2dReward, ForwardVelocityPlusAliveBonus) {
  // Free flight with no action and no joint motion: rootx moves at exactly its initial 1 m/s.
  auto env = env_at(kId, kInAir, with(kZeroQvel, 0, 1.0));
  Obs obs;
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_NEAR(env->data()->qpos[0], 0.008, 1e-9);
  EXPECT_NEAR(r.reward, 2.0, 1e-6);
  EXPECT_FALSE(r.terminated);
  EXPECT_NEAR(env_at(kId, kInAir, with(kZeroQvel, 0, -3.0))->step(kZeroAction, obs).reward, -2.0, 1e-6);
}

TEST(Walker2dReward, ControlCostUsesTheUnclippedAction) {
  // MuJoCo clamps ctrl to ±1, so both actions move the walker identically; only the cost differs.
  expect_control_cost_uses_unclipped_action(kId, kQpos0, kZeroQvel, {1.0, -0.5, -1.0, 0.25, 1.0, -1.0},
                                            {2.0, -0.5, -3.0, 0.25, 1.5, -1.0},
                                            1e-3 * ((4.0 + 9.0 + 2.25) - (1.0 + 1.0 + 1.0)));
}

TEST(Walker2dReward, MatchesFormulaOnContact) {
  const std::vector a = {0.3, -0.5, 0.9, -0.2, 0.7, -0.1};
  const double control = sum_of_squares(a);
  expect_reward_formula_on_contact(kId, a, 60, /*may_terminate=*/true,
                                   [=](double dx) { return dx / 0.008 + 1.0 - 1e-3 * control; });
}

TEST(Walker2dTermination, HeightStrictlyBetweenPointEightAndTwo) {
  EXPECT_FALSE(healthy_at(with(kQpos0, 1, 0.8)));
  EXPECT_TRUE(healthy_at(with(kQpos0, 1, 0.8001)));
  EXPECT_FALSE(healthy_at(with(kQpos0, 1, 2.0)));
  EXPECT_TRUE(healthy_at(with(kQpos0, 1, 1.9999)));
}

TEST(Walker2dTermination, AngleStrictlyInsideOne) {
  EXPECT_FALSE(healthy_at(with(kQpos0, 2, 1.0)));
  EXPECT_FALSE(healthy_at(with(kQpos0, 2, -1.0)));
  EXPECT_TRUE(healthy_at(with(kQpos0, 2, 0.9999)));
  EXPECT_TRUE(healthy_at(with(kQpos0, 2, -0.9999)));
}

TEST(Walker2dTermination, NoStateRangeCheck) {
  // Unlike Hopper: huge joint angles and velocities do not end the episode.
  std::vector<double> qvel(9, 500.0);
  EXPECT_TRUE(healthy_at(with(kQpos0, 4, 200.0), qvel));
  EXPECT_TRUE(healthy_at(with(kQpos0, 0, -1e6)));
}

TEST(Walker2dTermination, AliveBonusIsPaidOnTheTerminalStep) {
  auto env = env_at(kId, with(kInAir, 2, 1.2), kZeroQvel);
  const double x_before = env->data()->qpos[0];
  Obs obs;
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_NEAR(r.reward - (env->data()->qpos[0] - x_before) / 0.008, 1.0, 1e-12);
}

}  // namespace
}  // namespace es::env
