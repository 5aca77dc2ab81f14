// reset_physics against mj_resetData, on every task's model: after a long dirty history, the two resets continue
// bit for bit through contact-rich steps, and an env reset after an episode matches a freshly built env.

#include "common/env/physics_reset.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "common/env/env.h"
#include "tests/env/test_util.h"

namespace es::env {
namespace {

using testing::contact_options;
using testing::make_mujoco_env;

struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Uniform controls over the ctrlrange, the same for every data given the same rng.
void random_controls(const mjModel* m, Rng& rng, mjData* d) {
  for (int i = 0; i < m->nu; ++i)
    d->ctrl[i] = rng.uniform(m->actuator_ctrlrange[2 * i], m->actuator_ctrlrange[2 * i + 1]);
}

bool same(const mjtNum* a, const mjtNum* b, int n) { return std::memcmp(a, b, sizeof(mjtNum) * n) == 0; }

class PhysicsReset : public ::testing::TestWithParam<std::string> {};

INSTANTIATE_TEST_SUITE_P(AllTasks, PhysicsReset, ::testing::ValuesIn(known_envs()),
                         [](const auto& info) {
                           std::string name = info.param;
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST_P(PhysicsReset, ContinuesBitForBitAsMjResetDataDoes) {
  const auto env = make_mujoco_env(GetParam());
  const mjModel* m = env->model();
  DataPtr ours(mj_makeData(m)), reference(mj_makeData(m));
  // Different histories, both ending mid-contact with constraint scratch, warm starts and forces left behind.
  Rng history(1);
  for (int t = 0; t < 700; ++t) {
    random_controls(m, history, ours.get());
    mj_step(m, ours.get());
    if (t < 300) {
      random_controls(m, history, reference.get());
      mj_step(m, reference.get());
    }
  }
  mj_rnePostConstraint(m, ours.get());
  ASSERT_GT(ours->nefc, 0) << "the dirty history should end with constraints active";

  reset_physics(m, ours.get());
  mj_resetData(m, reference.get());
  Rng start(2);
  for (int i = 0; i < m->nv; ++i) ours->qvel[i] = reference->qvel[i] = start.uniform(-0.5, 0.5);
  mj_forward(m, ours.get());
  mj_forward(m, reference.get());
  ASSERT_TRUE(same(ours->cfrc_ext, reference->cfrc_ext, 6 * m->nbody)) << "contact forces are not carried over";

  Rng controls(3);
  int contact_steps = 0;
  for (int t = 0; t < 400; ++t) {
    random_controls(m, controls, ours.get());
    std::memcpy(reference->ctrl, ours->ctrl, sizeof(mjtNum) * m->nu);
    mj_step(m, ours.get());
    mj_step(m, reference.get());
    mj_rnePostConstraint(m, ours.get());
    mj_rnePostConstraint(m, reference.get());
    ASSERT_EQ(ours->time, reference->time) << "step " << t;
    ASSERT_EQ(ours->ncon, reference->ncon) << "step " << t;
    ASSERT_EQ(ours->nefc, reference->nefc) << "step " << t;
    ASSERT_EQ(ours->solver_iter, reference->solver_iter) << "step " << t;
    ASSERT_TRUE(same(ours->qpos, reference->qpos, m->nq)) << "step " << t;
    ASSERT_TRUE(same(ours->qvel, reference->qvel, m->nv)) << "step " << t;
    ASSERT_TRUE(same(ours->qacc_warmstart, reference->qacc_warmstart, m->nv)) << "step " << t;
    ASSERT_TRUE(same(ours->efc_force, reference->efc_force, ours->nefc)) << "step " << t;
    ASSERT_TRUE(same(ours->cfrc_ext, reference->cfrc_ext, 6 * m->nbody)) << "step " << t;
    contact_steps += ours->ncon > 0 ? 1 : 0;
  }
  EXPECT_GT(contact_steps, 0) << "the comparison should cover contacts";
}

TEST_P(PhysicsReset, AnEnvResetAfterAnEpisodeMatchesAFreshEnv) {
  const auto used = make_env(GetParam(), contact_options(true));
  const int obs_dim = used->spec().obs_dim, act_dim = used->spec().act_dim;
  std::vector<double> obs(obs_dim), fresh_obs(obs_dim), a(act_dim);
  Rng rng(5), actions(6);
  used->reset(rng, obs);
  for (int t = 0; t < 500; ++t) {
    for (int i = 0; i < act_dim; ++i) a[i] = actions.uniform(used->spec().action_low[i], used->spec().action_high[i]);
    const StepResult r = used->step(a, obs);
    if (r.terminated || r.truncated) used->reset(rng, obs);
  }

  const auto fresh = make_env(GetParam(), contact_options(true));
  Rng used_rng(7), fresh_rng(7);
  used->reset(used_rng, obs);
  fresh->reset(fresh_rng, fresh_obs);
  ASSERT_EQ(obs, fresh_obs);
  for (int t = 0; t < 300; ++t) {
    for (int i = 0; i < act_dim; ++i) a[i] = actions.uniform(used->spec().action_low[i], used->spec().action_high[i]);
    const StepResult r = used->step(a, obs);
    const StepResult f = fresh->step(a, fresh_obs);
    ASSERT_EQ(std::memcmp(obs.data(), fresh_obs.data(), sizeof(double) * obs_dim), 0) << "step " << t;
    ASSERT_EQ(r.reward, f.reward) << "step " << t;
    ASSERT_EQ(r.terminated, f.terminated) << "step " << t;
    if (r.terminated || r.truncated) break;
  }
}

}  // namespace
}  // namespace es::env
