#include "common/env/walker2d.h"

#include <utility>

#include "common/env/task_terms.h"

namespace es::env {
namespace {

constexpr double kMinHeight = 0.8;
constexpr double kMaxHeight = 2.0;
constexpr double kMaxAngle = 1.0;
constexpr double kVelocityClip = 10.0;
constexpr double kAliveBonus = 1.0;
constexpr double kControlCost = 1e-3;

TaskConfig walker2d_config() {
  return TaskConfig{.model_file = "walker2d.xml", .nq = 9, .nv = 9, .nu = 6, .obs_dim = 17, .frame_skip = 4,
                    .max_episode_steps = 1000, .reset_noise_scale = 5e-3, .velocity_noise = VelocityNoise::kUniform};
}

}  // namespace

Walker2d::Walker2d(std::string id, const EnvOptions& options) : MujocoEnv(std::move(id), walker2d_config(), options) {}

bool Walker2d::healthy() const {
  const double height = data()->qpos[1];
  const double angle = data()->qpos[2];
  return height > kMinHeight && height < kMaxHeight && angle > -kMaxAngle && angle < kMaxAngle;
}

double Walker2d::progress_x() const { return data()->qpos[0]; }

double Walker2d::reward(std::span<const double> action) const {
  return forward_velocity() + kAliveBonus - kControlCost * sum_of_squares(action);
}

void Walker2d::write_observation(std::span<double> obs) const {
  ObsWriter w(obs);
  w.put(data()->qpos + 1, 8);
  w.put_clipped(data()->qvel, 9, kVelocityClip);
}

}  // namespace es::env
