#pragma once
// What Humanoid-v2 and HumanoidStandup-v2 share: the simulation settings, the 376-entry observation, and the
// control and impact costs. They differ in the model (standing vs lying), the main reward term and termination.

#include <span>
#include <string>

#include "common/env/mujoco_env.h"

namespace es::env {

class HumanoidBase : public MujocoEnv {
 protected:
  HumanoidBase(std::string id, std::string model_file, const EnvOptions& options);

  // 0.1·Σa² + min(0.5e-6·Σ cfrc_ext², 10). Gym sums data.ctrl, which is the unclipped action. The impact term is 0
  // unless EnvOptions::contact_forces is set.
  double control_and_impact_cost(std::span<const double> action) const;
  // qpos[2:24] ‖ qvel[0:23] ‖ cinert (14×10) ‖ cvel (14×6) ‖ qfrc_actuator (23) ‖ cfrc_ext (14×6), unclipped and
  // world body included, all as mj_step left them.
  void write_observation(std::span<double> obs) const final;
};

}  // namespace es::env
