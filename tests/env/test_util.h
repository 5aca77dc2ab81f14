#pragma once
// Helpers shared by the env tests.

#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/env/hopper.h"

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

// A fresh directory, unique per process (ctest may run tests in parallel), removed on destruction.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("es_env_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

inline std::string read_file(const std::filesystem::path& path) {
  std::ostringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

}  // namespace es::env::testing
