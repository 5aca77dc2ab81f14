#pragma once
// Ant-v2 (v3 shares its semantics and defaults; v4 is a different task, obs 27 without the contact slice, and is
// not registered): walk a four-legged robot forward.

#include <span>
#include <string>

#include "common/env/mujoco_env.h"

namespace es::env {

class Ant final : public MujocoEnv {
 public:
  explicit Ant(std::string id = "Ant-v2", const EnvOptions& options = {});

  // Finite qpos and qvel, and 0.2 ≤ torso height ≤ 1.0 (inclusive).
  bool healthy() const override;

 protected:
  // The torso body's xpos x (Gym's get_body_com), lagged after mj_step as Gym reads it.
  double progress_x() const override;
  // Forward velocity − 0.5·Σa² − 0.5e-3·Σ clip(cfrc_ext, −1, 1)² + 1 alive bonus (also on the terminal step).
  // The contact term is 0 unless EnvOptions::contact_forces is set.
  double reward(std::span<const double> action) const override;
  // qpos[2:15] ‖ qvel[0:14] ‖ clip(cfrc_ext, −1, 1) for all 14 bodies (world included), 6 each.
  void write_observation(std::span<double> obs) const override;

 private:
  int torso_;
};

}  // namespace es::env
