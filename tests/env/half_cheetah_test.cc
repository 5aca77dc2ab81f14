// HalfCheetah-v2: the compiled half_cheetah.xml against the Gym model numbers (benchmark-facts §1.3), and the task's
// observation layout, reward terms and (absent) termination on chosen states (§1.2).

#include <gtest/gtest.h>

#include <array>
#include <numbers>
#include <vector>

#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::env_at;
using testing::expect_control_cost_uses_unclipped_action;
using testing::expect_reward_formula_on_contact;
using testing::id_of;
using testing::make_mujoco_env;
using testing::sum_of_squares;
using testing::with;

constexpr const char* kId = "HalfCheetah-v2";
using Obs = std::array<double, 17>;
const std::vector<double> kQpos0(9, 0.0);
const std::vector<double> kZeroQvel(9, 0.0);
// Torso 1.7 m up: nothing touches anything for a step.
const std::vector<double> kInAir = with(kQpos0, 1, 1.0);
const std::vector<double> kZeroAction(6, 0.0);

TEST(HalfCheetahModel, DimensionsAndMasses) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->nbody, 8);
  EXPECT_EQ(m->ngeom, 9);
  struct Mass {
    const char* body;
    double kg;
  };
  for (const Mass& b : {Mass{"torso", 6.2502}, Mass{"bthigh", 1.5435}, Mass{"bshin", 1.5874}, Mass{"bfoot", 1.0954},
                        Mass{"fthigh", 1.4381}, Mass{"fshin", 1.2008}, Mass{"ffoot", 0.88452}}) {
    EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, b.body)], b.kg, 1e-4) << b.body;
  }
  EXPECT_NEAR(mj_getTotalmass(m), 14.0, 1e-12) << "settotalmass";
}

TEST(HalfCheetahModel, TimingAndSolver) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_EQ(m->opt.solver, mjSOL_NEWTON);
  EXPECT_EQ(m->opt.iterations, 100);
  EXPECT_DOUBLE_EQ(env->spec().dt, 0.05);
}

TEST(HalfCheetahModel, JointsAndActuatorsInGymOrder) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  for (const char* root : {"rootx", "rootz", "rooty"}) {
    const int j = id_of(m, mjOBJ_JOINT, root);
    EXPECT_EQ(m->jnt_limited[j], 0) << root;
    EXPECT_EQ(m->jnt_stiffness[j], 0.0) << root;
    EXPECT_EQ(m->dof_armature[m->jnt_dofadr[j]], 0.0) << root;
    EXPECT_EQ(m->dof_damping[m->jnt_dofadr[j]], 0.0) << root;
  }
  struct Leg {
    const char* name;
    double lo, hi, stiffness, damping, gear;
  };
  const Leg legs[] = {{"bthigh", -0.52, 1.05, 240, 6, 120}, {"bshin", -0.785, 0.785, 180, 4.5, 90},
                      {"bfoot", -0.4, 0.785, 120, 3, 60},   {"fthigh", -1, 0.7, 180, 4.5, 120},
                      {"fshin", -1.2, 0.87, 120, 3, 60},    {"ffoot", -0.5, 0.5, 60, 1.5, 30}};
  for (int i = 0; i < 6; ++i) {
    const Leg& l = legs[i];
    const int j = id_of(m, mjOBJ_JOINT, l.name);
    EXPECT_EQ(j, 3 + i) << "qpos order";
    EXPECT_EQ(m->jnt_limited[j], 1) << l.name;
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j], l.lo) << l.name << " (radians)";
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j + 1], l.hi) << l.name;
    EXPECT_DOUBLE_EQ(m->jnt_stiffness[j], l.stiffness) << l.name;
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[j]], l.damping) << l.name;
    EXPECT_DOUBLE_EQ(m->dof_armature[m->jnt_dofadr[j]], 0.1) << l.name;
    EXPECT_DOUBLE_EQ(m->jnt_axis[3 * j + 1], 1.0) << l.name;
    EXPECT_DOUBLE_EQ(m->jnt_solref[mjNREF * j], 0.02) << l.name;
    EXPECT_DOUBLE_EQ(m->jnt_solimp[mjNIMP * j], 0.0) << l.name;
    EXPECT_DOUBLE_EQ(m->jnt_solimp[mjNIMP * j + 1], 0.8) << l.name;
    EXPECT_DOUBLE_EQ(m->jnt_solimp[mjNIMP * j + 2], 0.03) << l.name;
    EXPECT_EQ(m->actuator_trnid[2 * i], j) << "actuator " << i;
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], l.gear) << l.name;
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i], -1.0) << l.name;
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i + 1], 1.0) << l.name;
  }
}

TEST(HalfCheetahModel, Geoms) {
  auto env = make_mujoco_env(kId);
  const mjModel* m = env->model();
  struct Capsule {
    const char* name;
    double half_length;
  };
  for (const Capsule& c : {Capsule{"torso", 0.5}, Capsule{"head", 0.15}, Capsule{"bthigh", 0.145},
                           Capsule{"bshin", 0.15}, Capsule{"bfoot", 0.094}, Capsule{"fthigh", 0.133},
                           Capsule{"fshin", 0.106}, Capsule{"ffoot", 0.07}}) {
    const int g = id_of(m, mjOBJ_GEOM, c.name);
    EXPECT_EQ(m->geom_type[g], mjGEOM_CAPSULE) << c.name;
    EXPECT_NEAR(m->geom_size[3 * g], 0.046, 1e-12) << c.name;
    EXPECT_NEAR(m->geom_size[3 * g + 1], c.half_length, 1e-12) << c.name;
  }
  const int floor = id_of(m, mjOBJ_GEOM, "floor");
  for (int g = 0; g < m->ngeom; ++g) {
    EXPECT_EQ(m->geom_conaffinity[g], g == floor ? 1 : 0) << g;
    EXPECT_EQ(m->geom_condim[g], 3) << g;
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g], 0.4) << g;
    EXPECT_DOUBLE_EQ(m->geom_solimp[mjNIMP * g], 0.0) << g;
    EXPECT_DOUBLE_EQ(m->geom_solimp[mjNIMP * g + 1], 0.8) << g;
    EXPECT_DOUBLE_EQ(m->geom_solimp[mjNIMP * g + 2], 0.01) << g;
  }
}

// The head capsule's axis is z turned 0.87 rad about y, at (0.6, 0, 0.1) from the torso at height 0.7.
TEST(HalfCheetahModel, HeadPose) {
  auto env = env_at(kId, kQpos0, kZeroQvel);
  const int head = id_of(env->model(), mjOBJ_GEOM, "head");
  const double* p = env->data()->geom_xpos + 3 * head;
  const double* axis = env->data()->geom_xmat + 9 * head;  // row-major: column 2 is the capsule axis
  EXPECT_NEAR(p[0], 0.6, 1e-12);
  EXPECT_NEAR(p[2], 0.8, 1e-12);
  EXPECT_NEAR(axis[2], std::sin(0.87), 1e-12);
  EXPECT_NEAR(axis[8], std::cos(0.87), 1e-12);
}

TEST(HalfCheetahObservation, LayoutIsQposFromRootzThenUnclippedQvel) {
  const std::vector<double> qpos = {0.3, 0.1, 0.05, -0.2, -0.3, 0.1, -0.4, -0.5, 0.2};
  const std::vector<double> qvel = {15.0, -2.0, 3.0, 50.0, -15.0, 0.5, 10.0, -100.5, 9.5};
  auto env = env_at(kId, qpos, qvel);
  Obs obs;
  env->observe(obs);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(obs[i], qpos[i + 1]) << "obs[" << i << "]";
  for (int i = 0; i < 9; ++i) EXPECT_EQ(obs[8 + i], qvel[i]) << "obs[" << 8 + i << "]";
}

TEST(HalfCheetahReward, ForwardVelocityWithoutAliveBonus) {
  // Free flight with no action and no joint motion: rootx moves at exactly its initial 1 m/s.
  auto env = env_at(kId, kInAir, with(kZeroQvel, 0, 1.0));
  Obs obs;
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_NEAR(env->data()->qpos[0], 0.05, 1e-9);
  EXPECT_NEAR(r.reward, 1.0, 1e-6);
}

TEST(HalfCheetahReward, ControlCostUsesTheUnclippedAction) {
  expect_control_cost_uses_unclipped_action(kId, kQpos0, kZeroQvel, {1.0, -0.5, -1.0, 0.25, 1.0, -1.0},
                                            {2.0, -0.5, -3.0, 0.25, 1.5, -1.0},
                                            0.1 * ((4.0 + 9.0 + 2.25) - (1.0 + 1.0 + 1.0)));
}

TEST(HalfCheetahReward, MatchesFormulaOnContact) {
  const std::vector a = {0.3, -0.5, 0.9, -0.2, 0.7, -0.1};
  const double control = sum_of_squares(a);
  expect_reward_formula_on_contact(kId, a, 60, /*may_terminate=*/false,
                                   [=](double dx) { return dx / 0.05 - 0.1 * control; });
}

TEST(HalfCheetahTermination, NeverTerminates) {
  Obs obs;
  const std::vector<double> fast(9, 50.0);
  for (const auto& qpos : {with(kQpos0, 2, std::numbers::pi), with(kQpos0, 1, -0.6), with(kQpos0, 1, 100.0)}) {
    auto env = env_at(kId, qpos, fast);
    EXPECT_TRUE(env->healthy());
    EXPECT_FALSE(env->step(kZeroAction, obs).terminated);
  }
}

}  // namespace
}  // namespace es::env
