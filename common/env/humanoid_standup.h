#pragma once
// HumanoidStandup-v2: get up from lying on the floor. It never terminates. There is no v3; v4 is v2 with contact
// forces computed (EnvOptions::contact_forces), and is not registered because the default here leaves them at 0.

#include <span>
#include <string>

#include "common/env/humanoid_base.h"

namespace es::env {

class HumanoidStandup final : public HumanoidBase {
 public:
  explicit HumanoidStandup(std::string id = "HumanoidStandup-v2", const EnvOptions& options = {});

 protected:
  // Torso height qpos[2] / opt.timestep (0.003, not dt) − control and impact costs + 1.
  double reward(std::span<const double> action) const override;
};

}  // namespace es::env
