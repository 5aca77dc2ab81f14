#pragma once
// Walker2d-v2 (v3 and v4 share its semantics and defaults): walk forward on two legs without falling over.

#include <span>
#include <string>

#include "common/env/mujoco_env.h"

namespace es::env {

class Walker2d final : public MujocoEnv {
 public:
  explicit Walker2d(std::string id = "Walker2d-v2", const EnvOptions& options = {});

  // 0.8 < height < 2.0 and |torso angle| < 1, all strict. Unlike Hopper there is no finiteness or state-range check.
  bool healthy() const override;

 protected:
  double progress_x() const override;  // rootx
  // Forward velocity + 1 alive bonus (paid on the terminal step too) − 1e-3·Σa² on the unclipped action.
  double reward(std::span<const double> action) const override;
  // qpos[1:9] (height, torso angle, right then left thigh, leg, foot angles) ‖ clip(qvel, −10, 10).
  void write_observation(std::span<double> obs) const override;
};

}  // namespace es::env
