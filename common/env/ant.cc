#include "common/env/ant.h"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "common/env/task_terms.h"

namespace es::env {
namespace {

constexpr double kMinHeight = 0.2;
constexpr double kMaxHeight = 1.0;
constexpr double kContactClip = 1.0;
constexpr double kControlCost = 0.5;
constexpr double kContactCost = 0.5e-3;
constexpr double kAliveBonus = 1.0;

// qvel noise is 0.1·N(0, 1), not uniform like the qpos noise (which also perturbs the free joint's quaternion).
TaskConfig ant_config() {
  return TaskConfig{.model_file = "ant.xml", .nq = 15, .nv = 14, .nu = 8, .nbody = 14, .obs_dim = 111,
                    .frame_skip = 5, .max_episode_steps = 1000, .reset_noise_scale = 0.1,
                    .velocity_noise = VelocityNoise::kNormal};
}

}  // namespace

Ant::Ant(std::string id, const EnvOptions& options)
    : MujocoEnv(std::move(id), ant_config(), options), torso_(mj_name2id(model(), mjOBJ_BODY, "torso")) {
  if (torso_ < 0) throw std::runtime_error(spec().id + ": the model has no body named 'torso'");
}

bool Ant::healthy() const {
  const mjModel* m = model();
  const mjData* d = data();
  for (int i = 0; i < m->nq; ++i) {
    if (!std::isfinite(d->qpos[i])) return false;
  }
  for (int i = 0; i < m->nv; ++i) {
    if (!std::isfinite(d->qvel[i])) return false;
  }
  return d->qpos[2] >= kMinHeight && d->qpos[2] <= kMaxHeight;
}

double Ant::progress_x() const { return data()->xpos[3 * torso_]; }

double Ant::reward(std::span<const double> action) const {
  const double contact = clipped_sum_of_squares({data()->cfrc_ext, 6 * static_cast<size_t>(model()->nbody)},
                                                kContactClip);
  return forward_velocity() - kControlCost * sum_of_squares(action) - kContactCost * contact + kAliveBonus;
}

void Ant::write_observation(std::span<double> obs) const {
  const mjModel* m = model();
  const mjData* d = data();
  ObsWriter w(obs);
  w.put(d->qpos + 2, m->nq - 2);
  w.put(d->qvel, m->nv);
  w.put_clipped(d->cfrc_ext, 6 * m->nbody, kContactClip);
}

}  // namespace es::env
