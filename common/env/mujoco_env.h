#pragma once
// The MuJoCo plumbing shared by the locomotion tasks: model loading and checking, reset noise, frame skip, the
// time limit and state access. A task subclass only says how to observe, reward and terminate.

#include <mujoco/mujoco.h>

#include <memory>
#include <span>
#include <string>

#include "common/env/env.h"

namespace es::env {

enum class VelocityNoise { kUniform, kNormal };  // qvel noise: U(±scale) or scale·N(0, 1)

// What a task fixes about its simulation; the dims are checked against the compiled model.
struct TaskConfig {
  std::string model_file;  // file name looked up in the model dir, e.g. "hopper.xml"
  int nq = 0, nv = 0, nu = 0;
  int nbody = 0;  // checked only when set: by tasks whose observation has a slice per body (Ant, Humanoid)
  int obs_dim = 0;
  int frame_skip = 1;
  int max_episode_steps = 1000;
  double reset_noise_scale = 0.0;  // qpos always gets U(±scale)
  VelocityNoise velocity_noise = VelocityNoise::kUniform;
};

// The directory options resolve to: options.model_dir, else $ES_MODEL_DIR, else the build's default.
std::string model_dir(const EnvOptions& options);
// options.model_path if set, else <model_dir(options)>/<file_name>.
std::string model_path(const EnvOptions& options, const std::string& file_name);

class MujocoEnv : public Env {
 public:
  MujocoEnv(std::string id, const TaskConfig& config, const EnvOptions& options);
  MujocoEnv(const MujocoEnv&) = delete;
  MujocoEnv& operator=(const MujocoEnv&) = delete;

  const EnvSpec& spec() const final { return spec_; }
  void reset(Rng& rng, std::span<double> obs) final;
  // Terminated when the task's health check fails, or when MuJoCo found a NaN/huge state and reset it mid-step
  // (the physics diverged, so the episode cannot go on).
  StepResult step(std::span<const double> action, std::span<double> obs) final;

  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }
  // Writes qpos (nq) and qvel (nv) and runs mj_forward, as Gym's set_state does.
  void set_state(std::span<const double> qpos, std::span<const double> qvel);
  // The observation of the current state.
  void observe(std::span<double> obs) const;
  // The task's "not terminated" rule applied to the current state.
  virtual bool healthy() const { return true; }

  int elapsed_steps() const { return elapsed_steps_; }
  int frame_skip() const { return frame_skip_; }
  double reset_noise_scale() const { return reset_noise_scale_; }

 protected:
  // The x coordinate whose rate of change is the forward-velocity reward, read from data() as it stands (for body
  // positions that is Gym's lagged value). step() samples it before the substeps.
  virtual double progress_x() const { return 0.0; }
  // (progress_x() now − progress_x() before the substeps) / dt, for use in reward().
  double forward_velocity() const { return (progress_x() - x_before_) / spec_.dt; }
  // Called after the substeps, on the state exactly as mj_step left it (no extra mj_forward, as in Gym).
  virtual double reward(std::span<const double> action) const = 0;
  virtual void write_observation(std::span<double> obs) const = 0;

 private:
  struct ModelDeleter {
    void operator()(mjModel* m) const { mj_deleteModel(m); }
  };
  struct DataDeleter {
    void operator()(mjData* d) const { mj_deleteData(d); }
  };
  void check_obs_size(std::span<double> obs) const;
  uint32_t digest_of(const mjModel* m) const;  // EnvSpec::digest

  EnvSpec spec_;
  std::unique_ptr<mjModel, ModelDeleter> model_;
  std::unique_ptr<mjData, DataDeleter> data_;
  int frame_skip_;
  double reset_noise_scale_;
  VelocityNoise velocity_noise_;
  bool contact_forces_;
  double x_before_ = 0.0;
  int elapsed_steps_ = 0;
  bool episode_active_ = false;
};

}  // namespace es::env
