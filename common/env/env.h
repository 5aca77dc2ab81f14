#pragma once
// The environment interface every actor and evaluator steps: Gym MuJoCo locomotion semantics (float64 observations,
// unclipped actions, terminated vs. time-limit truncated), behind a factory keyed by Gym id.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "common/rng.h"

namespace es::env {

struct EnvSpec {
  std::string id;                         // the id it was made with, e.g. "Hopper-v2"
  int obs_dim = 0;
  int act_dim = 0;
  int max_episode_steps = 1000;
  double dt = 0.0;                        // seconds per env step: timestep * frame_skip
  std::vector<double> action_low, action_high;  // the actuators' ctrlrange
  // A CRC-32 of the compiled model (MuJoCo's binary form) and the options that change transitions: equal digests
  // step alike, so processes compare them at the handshake (another model file, option or MuJoCo build differs).
  uint32_t digest = 0;
};

// Gym semantics: truncated = the time limit was hit on a step that did not terminate.
struct StepResult {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
};

struct EnvOptions {
  std::string model_path;         // explicit MJCF file; empty → <model_dir>/<task file>
  std::string model_dir;          // empty → $ES_MODEL_DIR if set, else the compile-time default
  double reset_noise_scale = -1;  // <0 → the task's default; 0 → start exactly at qpos0, zero qvel
  bool contact_forces = false;    // call mj_rnePostConstraint after stepping (for tasks that observe cfrc_ext)
};

// A single environment instance; not thread-safe, cheap to step, allocates nothing in reset/step.
// step() must follow a reset() and may not continue an episode that has terminated or been truncated.
class Env {
 public:
  virtual ~Env() = default;
  virtual const EnvSpec& spec() const = 0;
  // Starts an episode; writes the first observation (obs.size() must be spec().obs_dim).
  virtual void reset(Rng& rng, std::span<double> obs) = 0;
  // Applies action (size act_dim, finite; not clipped here) and writes the next observation.
  virtual StepResult step(std::span<const double> action, std::span<double> obs) = 0;
};

// Throws std::invalid_argument on an unknown id, std::runtime_error when the model file is missing, cannot be
// parsed, or does not have the dimensions the task expects.
std::unique_ptr<Env> make_env(const std::string& id, const EnvOptions& options = {});

// Every id make_env accepts, in registration order.
std::vector<std::string> known_envs();

}  // namespace es::env
