#pragma once
// Hopper-v2 (v3 and v4 share its semantics and defaults): hop forward on one leg without falling over.

#include <span>
#include <string>

#include "common/env/mujoco_env.h"

namespace es::env {

class Hopper final : public MujocoEnv {
 public:
  explicit Hopper(std::string id = "Hopper-v2", const EnvOptions& options = {});

  // Finite state, |qpos[2:]| and |qvel| < 100, height > 0.7, |torso angle| < 0.2; all strict, qvel unclipped.
  bool healthy() const override;

 protected:
  double progress_x() const override;  // rootx
  // Forward velocity + 1 alive bonus (paid on the terminal step too) − 1e-3·Σa² on the unclipped action.
  double reward(std::span<const double> action) const override;
  // qpos[1:6] (height, torso angle, thigh, leg, foot angles) ‖ clip(qvel, −10, 10).
  void write_observation(std::span<double> obs) const override;
};

}  // namespace es::env
