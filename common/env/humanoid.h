#pragma once
// Humanoid-v2 (and v3): walk a 17-joint humanoid forward without falling. Humanoid-v4 drops the impact cost, so it
// is a different task and is not registered.

#include <span>
#include <string>

#include "common/env/humanoid_base.h"

namespace es::env {

class Humanoid final : public HumanoidBase {
 public:
  // Gym's v2 keeps the torso height in [1, 2] inclusive; v3 wants it strictly inside (1, 2). The two differ only
  // when the height is exactly 1 or 2.
  enum class HeightBounds { kInclusive, kExclusive };

  explicit Humanoid(std::string id = "Humanoid-v2", const EnvOptions& options = {},
                    HeightBounds bounds = HeightBounds::kInclusive);

  // Torso height qpos[2] within [1, 2] (see HeightBounds).
  bool healthy() const override;

 protected:
  // The x of the body_mass-weighted mean of xipos (the centre of mass), lagged after mj_step as Gym reads it.
  double progress_x() const override;
  // 1.25·forward velocity of the centre of mass − control and impact costs + 5 alive bonus (also on the terminal
  // step).
  double reward(std::span<const double> action) const override;

 private:
  HeightBounds bounds_;
};

}  // namespace es::env
