#include "common/env/hopper.h"

#include <cmath>
#include <utility>

#include "common/env/task_terms.h"

namespace es::env {
namespace {

constexpr double kHealthyHeight = 0.7;
constexpr double kHealthyAngle = 0.2;
constexpr double kStateBound = 100.0;
constexpr double kVelocityClip = 10.0;
constexpr double kAliveBonus = 1.0;
constexpr double kControlCost = 1e-3;

TaskConfig hopper_config() {
  return TaskConfig{.model_file = "hopper.xml", .nq = 6, .nv = 6, .nu = 3, .obs_dim = 11, .frame_skip = 4,
                    .max_episode_steps = 1000, .reset_noise_scale = 5e-3, .velocity_noise = VelocityNoise::kUniform};
}

}  // namespace

Hopper::Hopper(std::string id, const EnvOptions& options) : MujocoEnv(std::move(id), hopper_config(), options) {}

bool Hopper::healthy() const {
  const mjData* d = data();
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(d->qpos[i]) || !std::isfinite(d->qvel[i])) return false;
  }
  // Gym's s[2:] over s = [qpos, qvel]: qpos from index 2 on, and every qvel entry.
  for (int i = 2; i < 6; ++i) {
    if (!(std::abs(d->qpos[i]) < kStateBound)) return false;
  }
  for (int i = 0; i < 6; ++i) {
    if (!(std::abs(d->qvel[i]) < kStateBound)) return false;
  }
  return d->qpos[1] > kHealthyHeight && std::abs(d->qpos[2]) < kHealthyAngle;
}

double Hopper::progress_x() const { return data()->qpos[0]; }

double Hopper::reward(std::span<const double> action) const {
  return forward_velocity() + kAliveBonus - kControlCost * sum_of_squares(action);
}

void Hopper::write_observation(std::span<double> obs) const {
  ObsWriter w(obs);
  w.put(data()->qpos + 1, 5);
  w.put_clipped(data()->qvel, 6, kVelocityClip);
}

}  // namespace es::env
