// The compiled hopper.xml against the Gym Hopper-v2 model numbers (benchmark-facts §1.1, §1.3).

#include <gtest/gtest.h>

#include <string>

#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::id_of;
using testing::kDeg;
using testing::make_hopper;

TEST(HopperModel, Dimensions) {
  auto env = make_hopper();
  const mjModel* m = env->model();
  EXPECT_EQ(m->nq, 6);
  EXPECT_EQ(m->nv, 6);
  EXPECT_EQ(m->nu, 3);
  EXPECT_EQ(m->nbody, 5);
  EXPECT_EQ(m->njnt, 6);
  EXPECT_EQ(m->ngeom, 5);
}

TEST(HopperModel, BodyMassesMatchGym) {
  auto env = make_hopper();
  const mjModel* m = env->model();
  EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, "torso")], 3.6652, 1e-3);
  EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, "thigh")], 4.0579, 1e-3);
  EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, "leg")], 2.7814, 1e-3);
  EXPECT_NEAR(m->body_mass[id_of(m, mjOBJ_BODY, "foot")], 5.3156, 1e-3);
  EXPECT_NEAR(mj_getTotalmass(m), 15.820, 1e-3);
}

TEST(HopperModel, TimingAndSolver) {
  auto env = make_hopper();
  const mjModel* m = env->model();
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.002);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.solver, mjSOL_NEWTON);
  EXPECT_EQ(m->opt.iterations, 100);
  EXPECT_DOUBLE_EQ(m->opt.gravity[2], -9.81);
  EXPECT_EQ(env->frame_skip(), 4);
  EXPECT_DOUBLE_EQ(env->spec().dt, 0.008);
}

TEST(HopperModel, ActuatorsInGymOrder) {
  auto env = make_hopper();
  const mjModel* m = env->model();
  const char* joints[] = {"thigh_joint", "leg_joint", "foot_joint"};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(m->actuator_trnid[2 * i], id_of(m, mjOBJ_JOINT, joints[i])) << "actuator " << i;
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 200.0);
    EXPECT_EQ(m->actuator_ctrllimited[i], 1);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i], -1.0);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * i + 1], 1.0);
  }
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.action_low, (std::vector<double>{-1, -1, -1}));
  EXPECT_EQ(spec.action_high, (std::vector<double>{1, 1, 1}));
}

TEST(HopperModel, Joints) {
  auto env = make_hopper();
  const mjModel* m = env->model();
  for (const char* root : {"rootx", "rootz", "rooty"}) {
    const int j = id_of(m, mjOBJ_JOINT, root);
    EXPECT_EQ(m->jnt_limited[j], 0) << root;
    EXPECT_EQ(m->dof_armature[m->jnt_dofadr[j]], 0.0) << root;
    EXPECT_EQ(m->dof_damping[m->jnt_dofadr[j]], 0.0) << root;
  }
  EXPECT_EQ(m->jnt_type[id_of(m, mjOBJ_JOINT, "rootx")], mjJNT_SLIDE);
  EXPECT_EQ(m->jnt_type[id_of(m, mjOBJ_JOINT, "rootz")], mjJNT_SLIDE);
  EXPECT_EQ(m->jnt_type[id_of(m, mjOBJ_JOINT, "rooty")], mjJNT_HINGE);

  struct Hinge {
    const char* name;
    double lo_deg, hi_deg;
  };
  for (const Hinge& h : {Hinge{"thigh_joint", -150, 0}, Hinge{"leg_joint", -150, 0}, Hinge{"foot_joint", -45, 45}}) {
    const int j = id_of(m, mjOBJ_JOINT, h.name);
    EXPECT_EQ(m->jnt_limited[j], 1) << h.name;
    EXPECT_NEAR(m->jnt_range[2 * j], h.lo_deg * kDeg, 1e-12) << h.name;
    EXPECT_NEAR(m->jnt_range[2 * j + 1], h.hi_deg * kDeg, 1e-12) << h.name;
    EXPECT_DOUBLE_EQ(m->dof_armature[m->jnt_dofadr[j]], 1.0) << h.name;
    EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[j]], 1.0) << h.name;
    EXPECT_DOUBLE_EQ(m->jnt_axis[3 * j + 1], -1.0) << h.name;
  }
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(m->qpos0[i], testing::kHopperQpos0[i]) << i;
}

// Global positions at qpos0 of the body origins and joint anchors, from Gym's global-frame model.
TEST(HopperModel, GlobalGeometryAtRest) {
  auto env = make_hopper(testing::noise_options(0));
  env->set_state(testing::kHopperQpos0, testing::kZeroQvel);
  const mjModel* m = env->model();
  const mjData* d = env->data();
  auto expect_point = [](const double* p, double x, double z, const char* what) {
    EXPECT_NEAR(p[0], x, 1e-12) << what;
    EXPECT_NEAR(p[1], 0.0, 1e-12) << what;
    EXPECT_NEAR(p[2], z, 1e-12) << what;
  };
  expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, "torso"), 0, 1.25, "torso");
  expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, "thigh"), 0, 1.05, "thigh");
  expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, "leg"), 0, 0.35, "leg");
  expect_point(d->xpos + 3 * id_of(m, mjOBJ_BODY, "foot"), 0.13, 0, "foot");
  expect_point(d->xanchor + 3 * id_of(m, mjOBJ_JOINT, "thigh_joint"), 0, 1.05, "thigh_joint");
  expect_point(d->xanchor + 3 * id_of(m, mjOBJ_JOINT, "leg_joint"), 0, 0.6, "leg_joint");
  expect_point(d->xanchor + 3 * id_of(m, mjOBJ_JOINT, "foot_joint"), 0, 0.1, "foot_joint");
  // The foot capsule spans x in [-0.13, 0.26] at height 0.1: centre 0.065, half-length 0.195.
  expect_point(d->geom_xpos + 3 * id_of(m, mjOBJ_GEOM, "foot_geom"), 0.065, 0.1, "foot_geom");
}

TEST(HopperModel, Geoms) {
  auto env = make_hopper();
  const mjModel* m = env->model();
  struct Capsule {
    const char* name;
    double radius, half_length, friction;
  };
  for (const Capsule& c : {Capsule{"torso_geom", 0.05, 0.2, 0.9}, Capsule{"thigh_geom", 0.05, 0.225, 0.9},
                           Capsule{"leg_geom", 0.04, 0.25, 0.9}, Capsule{"foot_geom", 0.06, 0.195, 2.0}}) {
    const int g = id_of(m, mjOBJ_GEOM, c.name);
    EXPECT_EQ(m->geom_type[g], mjGEOM_CAPSULE) << c.name;
    EXPECT_NEAR(m->geom_size[3 * g], c.radius, 1e-12) << c.name;
    EXPECT_NEAR(m->geom_size[3 * g + 1], c.half_length, 1e-12) << c.name;
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g], c.friction) << c.name;
    EXPECT_EQ(m->geom_condim[g], 1) << c.name;
  }
  for (int g = 0; g < m->ngeom; ++g) {
    EXPECT_EQ(m->geom_contype[g], 1);
    EXPECT_EQ(m->geom_conaffinity[g], 1);
    EXPECT_DOUBLE_EQ(m->geom_margin[g], 0.001);
    EXPECT_DOUBLE_EQ(m->geom_solref[mjNREF * g], 0.02);
    EXPECT_DOUBLE_EQ(m->geom_solref[mjNREF * g + 1], 1.0);
    EXPECT_DOUBLE_EQ(m->geom_solimp[mjNIMP * g], 0.8);
    EXPECT_DOUBLE_EQ(m->geom_solimp[mjNIMP * g + 1], 0.8);
    EXPECT_DOUBLE_EQ(m->geom_solimp[mjNIMP * g + 2], 0.01);
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g + 1], 0.005);
    EXPECT_DOUBLE_EQ(m->geom_friction[3 * g + 2], 0.0001);
  }
  const int floor = id_of(m, mjOBJ_GEOM, "floor");
  EXPECT_EQ(m->geom_type[floor], mjGEOM_PLANE);
  EXPECT_EQ(m->geom_condim[floor], 3);
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * floor], 1.0);
}

TEST(HopperModel, Spec) {
  auto env = make_hopper();
  const EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.id, "Hopper-v2");
  EXPECT_EQ(spec.obs_dim, 11);
  EXPECT_EQ(spec.act_dim, 3);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_DOUBLE_EQ(env->reset_noise_scale(), 0.005);
}

}  // namespace
}  // namespace es::env
