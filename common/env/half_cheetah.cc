#include "common/env/half_cheetah.h"

#include <utility>

#include "common/env/task_terms.h"

namespace es::env {
namespace {

constexpr double kControlCost = 0.1;

// qvel noise is 0.1·N(0, 1), not uniform like the qpos noise.
TaskConfig half_cheetah_config() {
  return TaskConfig{.model_file = "half_cheetah.xml", .nq = 9, .nv = 9, .nu = 6, .obs_dim = 17, .frame_skip = 5,
                    .max_episode_steps = 1000, .reset_noise_scale = 0.1, .velocity_noise = VelocityNoise::kNormal};
}

}  // namespace

HalfCheetah::HalfCheetah(std::string id, const EnvOptions& options)
    : MujocoEnv(std::move(id), half_cheetah_config(), options) {}

double HalfCheetah::progress_x() const { return data()->qpos[0]; }

double HalfCheetah::reward(std::span<const double> action) const {
  return forward_velocity() - kControlCost * sum_of_squares(action);
}

void HalfCheetah::write_observation(std::span<double> obs) const {
  ObsWriter w(obs);
  w.put(data()->qpos + 1, 8);
  w.put(data()->qvel, 9);
}

}  // namespace es::env
