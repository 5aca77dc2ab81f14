#include "common/env/humanoid.h"

#include <utility>

namespace es::env {
namespace {

constexpr double kMinHeight = 1.0;
constexpr double kMaxHeight = 2.0;
constexpr double kForwardWeight = 1.25;
constexpr double kAliveBonus = 5.0;

}  // namespace

Humanoid::Humanoid(std::string id, const EnvOptions& options, HeightBounds bounds)
    : HumanoidBase(std::move(id), "humanoid.xml", options), bounds_(bounds) {}

bool Humanoid::healthy() const {
  const double z = data()->qpos[2];
  // Written as Gym writes each version, so a NaN height also behaves the same: v2 tests for leaving the range,
  // v3 for being inside it.
  if (bounds_ == HeightBounds::kInclusive) return !(z < kMinHeight || z > kMaxHeight);
  return kMinHeight < z && z < kMaxHeight;
}

double Humanoid::progress_x() const {
  const mjModel* m = model();
  const mjData* d = data();
  double weighted_x = 0.0, mass = 0.0;
  for (int b = 0; b < m->nbody; ++b) {
    weighted_x += m->body_mass[b] * d->xipos[3 * b];
    mass += m->body_mass[b];
  }
  return weighted_x / mass;
}

double Humanoid::reward(std::span<const double> action) const {
  return kForwardWeight * forward_velocity() - control_and_impact_cost(action) + kAliveBonus;
}

}  // namespace es::env
