#pragma once
// HalfCheetah-v2 (v3 and v4 share its semantics and defaults): run forward; the episode never terminates, it only
// reaches the time limit.

#include <span>
#include <string>

#include "common/env/mujoco_env.h"

namespace es::env {

class HalfCheetah final : public MujocoEnv {
 public:
  explicit HalfCheetah(std::string id = "HalfCheetah-v2", const EnvOptions& options = {});

 protected:
  double progress_x() const override;  // rootx
  // Forward velocity − 0.1·Σa² on the unclipped action; no alive bonus.
  double reward(std::span<const double> action) const override;
  // qpos[1:9] (rootz offset from the 0.7 start, torso angle, back then front thigh, shin, foot angles) ‖ qvel,
  // nothing clipped.
  void write_observation(std::span<double> obs) const override;
};

}  // namespace es::env
