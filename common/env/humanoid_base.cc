#include "common/env/humanoid_base.h"

#include <algorithm>
#include <utility>

#include "common/env/task_terms.h"

namespace es::env {
namespace {

constexpr double kControlCost = 0.1;
constexpr double kImpactCost = 0.5e-6;
constexpr double kMaxImpactCost = 10.0;

}  // namespace

HumanoidBase::HumanoidBase(std::string id, std::string model_file, const EnvOptions& options)
    : MujocoEnv(std::move(id),
                TaskConfig{.model_file = std::move(model_file), .nq = 24, .nv = 23, .nu = 17, .nbody = 14,
                           .obs_dim = 376, .frame_skip = 5, .max_episode_steps = 1000, .reset_noise_scale = 1e-2,
                           .velocity_noise = VelocityNoise::kUniform},
                options) {}

double HumanoidBase::control_and_impact_cost(std::span<const double> action) const {
  const double impact = sum_of_squares({data()->cfrc_ext, 6 * static_cast<size_t>(model()->nbody)});
  return kControlCost * sum_of_squares(action) + std::min(kImpactCost * impact, kMaxImpactCost);
}

void HumanoidBase::write_observation(std::span<double> obs) const {
  const mjModel* m = model();
  const mjData* d = data();
  ObsWriter w(obs);
  w.put(d->qpos + 2, m->nq - 2);
  w.put(d->qvel, m->nv);
  w.put(d->cinert, 10 * m->nbody);
  w.put(d->cvel, 6 * m->nbody);
  w.put(d->qfrc_actuator, m->nv);
  w.put(d->cfrc_ext, 6 * m->nbody);
}

}  // namespace es::env
