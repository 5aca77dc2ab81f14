#pragma once
// Helpers shared by the env tests.

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numbers>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/env/hopper.h"
#include "tests/common/temp_dir.h"

namespace es::env::testing {

constexpr double kDeg = std::numbers::pi / 180.0;

// The id of a named model object; fails the test if there is none.
inline int id_of(const mjModel* m, mjtObj type, const char* name) {
  const int id = mj_name2id(m, type, name);
  EXPECT_GE(id, 0) << "no object named " << name;
  return id;
}

// Hopper's qpos0: rootz has ref 1.25, everything else starts at 0.
constexpr std::array<double, 6> kHopperQpos0 = {0.0, 1.25, 0.0, 0.0, 0.0, 0.0};
constexpr std::array<double, 6> kZeroQvel = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};

// Option builders: designated initializers that skip members trip GCC 12's -Wmissing-field-initializers.
inline EnvOptions noise_options(double reset_noise_scale) {
  EnvOptions o;
  o.reset_noise_scale = reset_noise_scale;
  return o;
}
inline EnvOptions path_options(const std::string& model_path) {
  EnvOptions o;
  o.model_path = model_path;
  return o;
}
inline EnvOptions dir_options(const std::string& model_dir) {
  EnvOptions o;
  o.model_dir = model_dir;
  return o;
}

inline EnvOptions contact_options(bool contact_forces) {
  EnvOptions o;
  o.contact_forces = contact_forces;
  return o;
}

inline std::unique_ptr<Hopper> make_hopper(const EnvOptions& options = {}) {
  return std::make_unique<Hopper>("Hopper-v2", options);
}

// make_env's result as the MujocoEnv every registered task is, for the state access tests need.
inline std::unique_ptr<MujocoEnv> make_mujoco_env(const std::string& id, const EnvOptions& options = {}) {
  std::unique_ptr<Env> env = make_env(id, options);
  if (dynamic_cast<MujocoEnv*>(env.get()) == nullptr) throw std::logic_error(id + " is not a MujocoEnv");
  return std::unique_ptr<MujocoEnv>(static_cast<MujocoEnv*>(env.release()));
}

// An env that has been reset (so step() is allowed) and then put in a chosen state.
inline std::unique_ptr<MujocoEnv> env_at(const std::string& id, std::span<const double> qpos,
                                         std::span<const double> qvel, const EnvOptions& options = noise_options(0)) {
  auto env = make_mujoco_env(id, options);
  std::vector<double> obs(env->spec().obs_dim);
  Rng rng(0);
  env->reset(rng, obs);
  env->set_state(qpos, qvel);
  return env;
}

// The model's qpos0, for building states from.
inline std::vector<double> qpos0_of(const MujocoEnv& env) {
  return {env.model()->qpos0, env.model()->qpos0 + env.model()->nq};
}

inline std::vector<double> with(std::vector<double> v, int i, double x) {
  v[i] = x;
  return v;
}

// Σ x², what a control cost weights.
inline double sum_of_squares(std::span<const double> v) {
  double sum = 0.0;
  for (double x : v) sum += x * x;
  return sum;
}

// A step from (qpos, qvel) under two actions MuJoCo clamps alike: identical obs bits, rewards cost_difference apart.
inline void expect_control_cost_uses_unclipped_action(const std::string& id, std::span<const double> qpos,
                                                      std::span<const double> qvel, const std::vector<double>& clipped,
                                                      const std::vector<double>& unclipped, double cost_difference) {
  SCOPED_TRACE(id);
  auto a = env_at(id, qpos, qvel);
  auto b = env_at(id, qpos, qvel);
  std::vector<double> obs_a(a->spec().obs_dim), obs_b(b->spec().obs_dim);
  const StepResult ra = a->step(clipped, obs_a);
  const StepResult rb = b->step(unclipped, obs_b);
  EXPECT_EQ(std::memcmp(obs_a.data(), obs_b.data(), obs_a.size() * sizeof(double)), 0);
  EXPECT_NEAR(ra.reward - rb.reward, cost_difference, 1e-12);
}

// From a seed-3 noisy reset, `action` for `steps` steps (fewer if may_terminate): each reward is reward_of(rootx's dx).
inline void expect_reward_formula_on_contact(const std::string& id, const std::vector<double>& action, int steps,
                                             bool may_terminate, const std::function<double(double dx)>& reward_of) {
  SCOPED_TRACE(id);
  auto env = make_mujoco_env(id);
  Rng rng(3);
  std::vector<double> obs(env->spec().obs_dim);
  env->reset(rng, obs);
  for (int t = 0; t < steps; ++t) {
    const double x_before = env->data()->qpos[0];
    const StepResult r = env->step(action, obs);
    ASSERT_NEAR(r.reward, reward_of(env->data()->qpos[0] - x_before), 1e-9) << "step " << t;
    if (r.terminated) {
      ASSERT_TRUE(may_terminate) << "terminated at step " << t;
      return;
    }
  }
}

// Re-placed at (qpos, qvel) each step to stay healthy, a reset env truncates on step 1000 only, then throws till reset.
inline void expect_truncation_at_step_1000(MujocoEnv& env, std::span<const double> qpos, std::span<const double> qvel,
                                           Rng& rng) {
  std::vector<double> obs(env.spec().obs_dim);
  const std::vector<double> zero(env.spec().act_dim, 0.0);
  for (int t = 1; t <= 1000; ++t) {
    env.set_state(qpos, qvel);
    const StepResult r = env.step(zero, obs);
    ASSERT_FALSE(r.terminated) << "step " << t;
    ASSERT_EQ(r.truncated, t == 1000) << "step " << t;
    ASSERT_EQ(env.elapsed_steps(), t);
  }
  EXPECT_THROW(env.step(zero, obs), std::logic_error);
  env.reset(rng, obs);
  EXPECT_EQ(env.elapsed_steps(), 0);
  EXPECT_FALSE(env.step(zero, obs).truncated);
}

// 999 healthy steps at (qpos, qvel), then step 1000 from unhealthy_qpos terminates a reset env without truncating it.
inline void expect_termination_on_step_1000_is_not_truncation(MujocoEnv& env, std::span<const double> qpos,
                                                              std::span<const double> qvel,
                                                              std::span<const double> unhealthy_qpos) {
  std::vector<double> obs(env.spec().obs_dim);
  const std::vector<double> zero(env.spec().act_dim, 0.0);
  for (int t = 1; t < 1000; ++t) {
    env.set_state(qpos, qvel);
    ASSERT_FALSE(env.step(zero, obs).truncated);
  }
  env.set_state(unhealthy_qpos, qvel);
  const StepResult r = env.step(zero, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
}

using test::TempDir;

inline void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

inline std::string read_file(const std::filesystem::path& path) {
  std::ostringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

}  // namespace es::env::testing
