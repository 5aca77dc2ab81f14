#include "common/env/humanoid_standup.h"

#include <utility>

namespace es::env {
namespace {

constexpr double kAliveBonus = 1.0;

}  // namespace

HumanoidStandup::HumanoidStandup(std::string id, const EnvOptions& options)
    : HumanoidBase(std::move(id), "humanoid_standup.xml", options) {}

double HumanoidStandup::reward(std::span<const double> action) const {
  return data()->qpos[2] / model()->opt.timestep - control_and_impact_cost(action) + kAliveBonus;
}

}  // namespace es::env
