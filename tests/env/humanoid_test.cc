// Humanoid-v2/v3 and HumanoidStandup-v2: the compiled humanoid.xml and humanoid_standup.xml against the Gym model
// numbers (benchmark-facts §1.3), and the tasks' observation layout, reward terms and termination on chosen
// states (§1.2).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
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

constexpr const char* kHumanoid = "Humanoid-v2";
constexpr const char* kStandup = "HumanoidStandup-v2";
using Obs = std::vector<double>;
const std::vector<double> kZeroQvel(23, 0.0);
const std::vector<double> kZeroAction(17, 0.0);

std::vector<double> standing_qpos(double z = 1.4) {
  std::vector<double> q(24, 0.0);
  q[2] = z;
  q[3] = 1.0;
  return q;
}

// -------------------------------------------------------------------------------------------------- the models

struct JointFacts {
  const char* name;
  double lo, hi, stiffness, damping, armature;
};

// In qpos order; left_hip_y's lower limit differs between the two models.
std::vector<JointFacts> joint_facts(double left_hip_y_lo) {
  return {{"abdomen_z", -45, 45, 20, 5, 0.02},         {"abdomen_y", -75, 30, 10, 5, 0.02},
          {"abdomen_x", -35, 35, 10, 5, 0.02},         {"right_hip_x", -25, 5, 10, 5, 0.01},
          {"right_hip_z", -60, 35, 10, 5, 0.01},       {"right_hip_y", -110, 20, 20, 5, 0.008},
          {"right_knee", -160, -2, 0, 1, 0.006},       {"left_hip_x", -25, 5, 10, 5, 0.01},
          {"left_hip_z", -60, 35, 10, 5, 0.01},        {"left_hip_y", left_hip_y_lo, 20, 20, 5, 0.01},
          {"left_knee", -160, -2, 1, 1, 0.006},        {"right_shoulder1", -85, 60, 1, 1, 0.0068},
          {"right_shoulder2", -85, 60, 1, 1, 0.0051},  {"right_elbow", -90, 50, 0, 1, 0.0028},
          {"left_shoulder1", -60, 85, 1, 1, 0.0068},   {"left_shoulder2", -60, 85, 1, 1, 0.0051},
          {"left_elbow", -90, 50, 0, 1, 0.0028}};
}

void expect_humanoid_model(const std::string& id, double torso_z, double left_hip_y_lo) {
  SCOPED_TRACE(id);
  auto env = make_mujoco_env(id);
  const mjModel* m = env->model();
  EXPECT_EQ(m->nq, 24);
  EXPECT_EQ(m->nv, 23);
  EXPECT_EQ(m->nu, 17);
  EXPECT_EQ(m->nbody, 14);
  EXPECT_EQ(m->njnt, 18);
  EXPECT_EQ(m->ngeom, 18);

  struct Mass {
    const char* body;
    double kg;
  };
  for (const Mass& b : {Mass{"torso", 8.9075}, Mass{"lwaist", 2.2619}, Mass{"pelvis", 6.6162},
                        Mass{"right_thigh", 4.7518}, Mass{"left_thigh", 4.7518}, Mass{"right_shin", 2.7557},
                        Mass{"left_shin", 2.7557}, Mass{"right_foot", 1.7671}, Mass{"left_foot", 1.7671},
                        Mass{"right_upper_arm", 1.6611}, Mass{"left_upper_arm", 1.6611},
                        Mass{"right_lower_arm", 1.2295}, Mass{"left_lower_arm", 1.2295}}) {
    EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, b.body)], b.kg, 1e-4) << b.body;
  }
  EXPECT_NEAR(mj_getTotalmass(m), 42.116, 1e-3);

  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.solver, mjSOL_PGS);
  EXPECT_EQ(m->opt.iterations, 50);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.003);
  EXPECT_DOUBLE_EQ(env->spec().dt, 0.015);

  EXPECT_EQ(m->jnt_type[0], mjJNT_FREE);
  EXPECT_EQ(m->dof_armature[0], 0.0);
  EXPECT_EQ(m->dof_damping[0], 0.0);
  const std::vector<double> qpos0 = standing_qpos(torso_z);
  for (int i = 0; i < 24; ++i) EXPECT_DOUBLE_EQ(m->qpos0[i], qpos0[i]) << "qpos0[" << i << "]";
  const std::vector<JointFacts> joints = joint_facts(left_hip_y_lo);
  for (int i = 0; i < 17; ++i) {
    const JointFacts& f = joints[i];
    const int j = id_of(m, mjOBJ_JOINT, f.name);
    EXPECT_EQ(m->jnt_qposadr[j], 7 + i) << f.name;
    EXPECT_EQ(m->jnt_limited[j], 1) << f.name;
    EXPECT_NEAR(m->jnt_range[2 * j], f.lo * kDeg, 1e-12) << f.name;
    EXPECT_NEAR(m->jnt_range[2 * j + 1], f.hi * kDeg, 1e-12) << f.name;
    EXPECT_DOUBLE_EQ(m->jnt_stiffness[j], f.stiffness) << f.name;
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[j]], f.damping) << f.name;
    EXPECT_DOUBLE_EQ(m->dof_armature[m->jnt_dofadr[j]], f.armature) << f.name;
  }
  auto expect_axis = [&](const char* joint, double x, double y, double z) {
    const int j = id_of(m, mjOBJ_JOINT, joint);
    const double n = std::sqrt(x * x + y * y + z * z);
    EXPECT_NEAR(m->jnt_axis[3 * j], x / n, 1e-12) << joint;
    EXPECT_NEAR(m->jnt_axis[3 * j + 1], y / n, 1e-12) << joint;
    EXPECT_NEAR(m->jnt_axis[3 * j + 2], z / n, 1e-12) << joint;
  };
  expect_axis("left_hip_x", -1, 0, 0);
  expect_axis("left_hip_z", 0, 0, -1);
  expect_axis("right_knee", 0, -1, 0);
  expect_axis("right_shoulder1", 2, 1, 1);
  expect_axis("left_shoulder1", 2, -1, 1);
  expect_axis("right_shoulder2", 0, -1, 1);
  expect_axis("left_elbow", 0, -1, -1);

  // Gym's actuator order, with abdomen_y before abdomen_z.
  const char* actuated[] = {"abdomen_y",   "abdomen_z",  "abdomen_x",       "right_hip_x",     "right_hip_z",
                            "right_hip_y", "right_knee", "left_hip_x",      "left_hip_z",      "left_hip_y",
                            "left_knee",   "right_shoulder1", "right_shoulder2", "right_elbow", "left_shoulder1",
                            "left_shoulder2", "left_elbow"};
  const double gears[] = {100, 100, 100, 100, 100, 300, 200, 100, 100, 300, 200, 25, 25, 25, 25, 25, 25};
  for (int i = 0; i < 17; ++i) {
    EXPECT_EQ(m->actuator_trnid[2 * i], id_of(m, mjOBJ_JOINT, actuated[i])) << "actuator " << i;
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], gears[i]) << actuated[i];
    EXPECT_EQ(m->actuator_ctrllimited[i], 1) << actuated[i];
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i], -0.4) << actuated[i];
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i + 1], 0.4) << actuated[i];
  }

  const int floor = id_of(m, mjOBJ_GEOM, "floor");
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * floor], 1.0);
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * floor + 1], 0.1);
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * floor + 2], 0.1);
  for (int g = 0; g < m->ngeom; ++g) {
    EXPECT_EQ(m->geom_contype[g], 1) << g;
    EXPECT_EQ(m->geom_conaffinity[g], 1) << g << ": self-collision is on";
    EXPECT_DOUBLE_EQ(m->geom_margin[g], 0.001) << g;
    EXPECT_EQ(m->geom_condim[g], g == floor ? 3 : 1) << g;
  }
}

TEST(HumanoidModel, MatchesGym) { expect_humanoid_model(kHumanoid, 1.4, -110); }

TEST(HumanoidStandupModel, MatchesGym) { expect_humanoid_model(kStandup, 0.105, -120); }

TEST(HumanoidModel, StandsUpright) {
  auto env = env_at(kHumanoid, standing_qpos(), kZeroQvel);
  const mjModel* m = env->model();
  const double* head = env->data()->geom_xpos + 3 * id_of(m, mjOBJ_GEOM, "head");
  EXPECT_NEAR(head[2], 1.59, 1e-12);
  // Torso 1.4 − waist 0.26 − pelvis 0.165 − hip 0.04 − thigh 0.403 − shin 0.45, plus the sphere's 0.1 offset; the
  // two small waist rotations move it by under a millimetre.
  const double* foot = env->data()->geom_xpos + 3 * id_of(m, mjOBJ_GEOM, "right_foot");
  EXPECT_NEAR(foot[2], 0.182, 1e-3);
  EXPECT_GT(foot[2] - 0.075, 0.1) << "the feet start in the air";
}

TEST(HumanoidStandupModel, LiesOnTheFloor) {
  auto env = env_at(kStandup, standing_qpos(0.105), kZeroQvel);
  const mjModel* m = env->model();
  const mjData* d = env->data();
  const double* head = d->geom_xpos + 3 * id_of(m, mjOBJ_GEOM, "head");
  EXPECT_NEAR(head[0], -0.15, 1e-12);
  EXPECT_NEAR(head[2], 0.105, 1e-12);
  const double* foot = d->geom_xpos + 3 * id_of(m, mjOBJ_GEOM, "left_foot");
  EXPECT_NEAR(foot[0], 0.21 + 0.165 + 0.403 + 0.35, 2e-3);
  for (int g = 0; g < m->ngeom; ++g) EXPECT_LT(d->geom_xpos[3 * g + 2], 0.35) << mj_id2name(m, mjOBJ_GEOM, g);
}

// ---------------------------------------------------------------------------------------------- observation

// A state with every entry distinct and non-trivial, the torso tilted and airborne.
void distinct_state(std::vector<double>& qpos, std::vector<double>& qvel) {
  qpos = standing_qpos(1.5);
  qpos[0] = 0.2;
  qpos[1] = -0.3;
  const double half = 0.1;
  qpos[3] = std::cos(half);
  qpos[5] = std::sin(half);
  for (int i = 7; i < 24; ++i) qpos[i] = 0.01 * (i - 6) * (i % 2 == 0 ? 1 : -1);
  qvel.assign(23, 0.0);
  for (int i = 0; i < 23; ++i) qvel[i] = 0.05 * (i + 1) * (i % 3 == 0 ? -1 : 1);
}

// Gym's index map (benchmark-facts §1.2), written out rather than derived from the model.
void expect_layout(const Obs& obs, const mjData* d) {
  for (int i = 0; i < 22; ++i) ASSERT_EQ(obs[i], d->qpos[2 + i]) << "qpos[" << 2 + i << "]";
  for (int i = 0; i < 23; ++i) ASSERT_EQ(obs[22 + i], d->qvel[i]) << "qvel[" << i << "]";
  for (int i = 0; i < 140; ++i) ASSERT_EQ(obs[45 + i], d->cinert[i]) << "cinert[" << i << "]";
  for (int i = 0; i < 84; ++i) ASSERT_EQ(obs[185 + i], d->cvel[i]) << "cvel[" << i << "]";
  for (int i = 0; i < 23; ++i) ASSERT_EQ(obs[269 + i], d->qfrc_actuator[i]) << "qfrc_actuator[" << i << "]";
  for (int i = 0; i < 84; ++i) ASSERT_EQ(obs[292 + i], d->cfrc_ext[i]) << "cfrc_ext[" << i << "]";
}

TEST(HumanoidObservation, LayoutAfterSetState) {
  for (const char* id : {kHumanoid, kStandup}) {
    SCOPED_TRACE(id);
    std::vector<double> qpos, qvel;
    distinct_state(qpos, qvel);
    auto env = env_at(id, qpos, qvel);
    Obs obs(376);
    env->observe(obs);
    expect_layout(obs, env->data());
    for (int i = 0; i < 22; ++i) EXPECT_EQ(obs[i], qpos[2 + i]);
    for (int i = 0; i < 23; ++i) EXPECT_EQ(obs[22 + i], qvel[i]);
  }
}

TEST(HumanoidObservation, DerivedSlicesAreAsMjStepLeftThem) {
  for (const char* id : {kHumanoid, kStandup}) {
    SCOPED_TRACE(id);
    std::vector<double> qpos, qvel;
    distinct_state(qpos, qvel);
    auto env = env_at(id, qpos, qvel, contact_options(true));
    Obs obs(376);
    std::vector<double> a(17);
    for (int i = 0; i < 17; ++i) a[i] = 0.3 * std::sin(i + 1.0);
    for (int t = 0; t < 5; ++t) env->step(a, obs);
    const mjModel* m = env->model();
    const mjData* d = env->data();
    expect_layout(obs, d);

    // What is always zero: the world body's slices and the free joint's actuator force.
    for (int i = 0; i < 10; ++i) EXPECT_EQ(obs[45 + i], 0.0);
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(obs[185 + i], 0.0);
      EXPECT_EQ(obs[269 + i], 0.0);
      EXPECT_EQ(obs[292 + i], 0.0);
    }
    for (int i = 6; i < 23; ++i) EXPECT_NE(obs[269 + i], 0.0) << "qfrc_actuator[" << i << "]";

    // A fresh mj_forward on the final state gives different cinert and cvel: the observation keeps the values of
    // MuJoCo's last internal evaluation, as Gym's does. (qfrc_actuator is gear·ctrl here, the same at any state.)
    mjData* fresh = mj_makeData(m);
    mj_copyData(fresh, m, d);
    mj_forward(m, fresh);
    double cinert_lag = 0, cvel_lag = 0;
    for (int i = 0; i < 140; ++i) cinert_lag = std::max(cinert_lag, std::abs(obs[45 + i] - fresh->cinert[i]));
    for (int i = 0; i < 84; ++i) cvel_lag = std::max(cvel_lag, std::abs(obs[185 + i] - fresh->cvel[i]));
    mj_deleteData(fresh);
    EXPECT_GT(cinert_lag, 1e-9);
    EXPECT_GT(cvel_lag, 1e-9);
  }
}

// ----------------------------------------------------------------------------------------------------- reward

// Centre-of-mass x, independently of the env: Σ mass·xipos.x / Σ mass.
double com_x(const mjModel* m, const mjData* d) {
  double weighted = 0.0, total = 0.0;
  for (int b = 0; b < m->nbody; ++b) {
    weighted += m->body_mass[b] * d->xipos[3 * b];
    total += m->body_mass[b];
  }
  return weighted / total;
}

TEST(HumanoidReward, MatchesFormulaWithLaggedCentreOfMass) {
  auto env = make_mujoco_env(kHumanoid);
  const mjModel* m = env->model();
  const int torso = id_of(m, mjOBJ_BODY, "torso");
  Rng rng(3), actions(4);
  Obs obs(376);
  env->reset(rng, obs);
  std::vector<double> a(17);
  double torso_only_error = 0.0;
  int steps = 0;
  for (; steps < 100; ++steps) {
    double control = 0.0;
    for (double& x : a) {
      x = actions.uniform(-0.6, 0.6);  // beyond the ctrlrange: the cost uses the unclipped value
      control += x * x;
    }
    const double com_before = com_x(m, env->data()), torso_before = env->data()->xipos[3 * torso];
    const StepResult r = env->step(a, obs);
    const double forward = (com_x(m, env->data()) - com_before) / 0.015;
    ASSERT_NEAR(r.reward, 1.25 * forward - 0.1 * control + 5.0, 1e-9) << "step " << steps;
    const double torso_forward = (env->data()->xipos[3 * torso] - torso_before) / 0.015;
    torso_only_error = std::max(torso_only_error, std::abs(1.25 * (forward - torso_forward)));
    if (r.terminated) break;
  }
  EXPECT_GT(steps, 10);
  EXPECT_GT(torso_only_error, 1e-3) << "the mass weighting must matter for the test to mean anything";
}

TEST(HumanoidReward, ImpactCostIsCappedAtTen) {
  // Thrown at the floor at 10 m/s: the landing forces push 0.5e-6·Σ cfrc_ext² far past the cap.
  const std::vector<double> falling = with(kZeroQvel, 2, -10.0);
  for (const char* id : {kHumanoid, kStandup}) {
    SCOPED_TRACE(id);
    const std::vector<double> qpos = id == std::string(kHumanoid) ? standing_qpos() : standing_qpos(0.3);
    auto plain = env_at(id, qpos, falling);
    auto flagged = env_at(id, qpos, falling, contact_options(true));
    Obs o1(376), o2(376);
    bool capped = false;
    for (int t = 0; t < 10 && !capped; ++t) {
      const StepResult r1 = plain->step(kZeroAction, o1);
      const StepResult r2 = flagged->step(kZeroAction, o2);
      double sum = 0.0;
      for (int i = 292; i < 376; ++i) sum += o2[i] * o2[i];
      ASSERT_NEAR(r1.reward - r2.reward, std::min(0.5e-6 * sum, 10.0), 1e-9) << "step " << t;
      capped = 0.5e-6 * sum > 10.0;
      if (r1.terminated) break;
    }
    EXPECT_TRUE(capped);
  }
}

TEST(HumanoidStandupReward, HeightOverTimestepMinusControlPlusOne) {
  auto env = make_mujoco_env(kStandup);
  Rng rng(3), actions(4);
  Obs obs(376);
  env->reset(rng, obs);
  std::vector<double> a(17);
  for (int t = 0; t < 100; ++t) {
    double control = 0.0;
    for (double& x : a) {
      x = actions.uniform(-0.6, 0.6);
      control += x * x;
    }
    const StepResult r = env->step(a, obs);
    ASSERT_NEAR(r.reward, env->data()->qpos[2] / 0.003 - 0.1 * control + 1.0, 1e-9) << "step " << t;
    ASSERT_FALSE(r.terminated);
  }
}

TEST(HumanoidStandupReward, LyingStillEarnsAboutThirtySix) {
  auto env = env_at(kStandup, standing_qpos(0.105), kZeroQvel);
  Obs obs(376);
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_NEAR(r.reward, env->data()->qpos[2] / 0.003 + 1.0, 1e-9);
  EXPECT_NEAR(r.reward, 0.105 / 0.003 + 1.0, 2.0) << "the floor lifts the torso a few millimetres at first";
}

// ------------------------------------------------------------------------------------------------ termination

bool humanoid_healthy_at(const char* id, double z) { return env_at(id, standing_qpos(z), kZeroQvel)->healthy(); }

TEST(HumanoidTermination, V2KeepsHeightInClosedRangeOneToTwo) {
  EXPECT_TRUE(humanoid_healthy_at(kHumanoid, 1.0));
  EXPECT_FALSE(humanoid_healthy_at(kHumanoid, 0.9999));
  EXPECT_TRUE(humanoid_healthy_at(kHumanoid, 2.0));
  EXPECT_FALSE(humanoid_healthy_at(kHumanoid, 2.0001));
}

TEST(HumanoidTermination, V3KeepsHeightInOpenRangeOneToTwo) {
  EXPECT_FALSE(humanoid_healthy_at("Humanoid-v3", 1.0));
  EXPECT_TRUE(humanoid_healthy_at("Humanoid-v3", 1.0001));
  EXPECT_FALSE(humanoid_healthy_at("Humanoid-v3", 2.0));
  EXPECT_TRUE(humanoid_healthy_at("Humanoid-v3", 1.9999));
}

TEST(HumanoidTermination, AliveBonusIsPaidOnTheTerminalStep) {
  auto env = env_at(kHumanoid, standing_qpos(2.5), kZeroQvel);
  const double com_before = com_x(env->model(), env->data());
  Obs obs(376);
  const StepResult r = env->step(kZeroAction, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_NEAR(r.reward, 1.25 * (com_x(env->model(), env->data()) - com_before) / 0.015 + 5.0, 1e-9);
}

TEST(HumanoidStandupTermination, NeverTerminates) {
  Obs obs(376);
  for (double z : {0.105, 0.5, 1.4, 3.0}) {
    auto env = env_at(kStandup, standing_qpos(z), kZeroQvel);
    EXPECT_TRUE(env->healthy()) << z;
    EXPECT_FALSE(env->step(kZeroAction, obs).terminated) << z;
  }
}

}  // namespace
}  // namespace es::env
