#include "common/env/env.h"

#include <stdexcept>

#include "common/env/ant.h"
#include "common/env/half_cheetah.h"
#include "common/env/hopper.h"
#include "common/env/humanoid.h"
#include "common/env/humanoid_standup.h"
#include "common/env/walker2d.h"

namespace es::env {
namespace {

using Factory = std::unique_ptr<Env> (*)(const std::string& id, const EnvOptions& options);

template <class Task>
std::unique_ptr<Env> make(const std::string& id, const EnvOptions& options) {
  return std::make_unique<Task>(id, options);
}

std::unique_ptr<Env> make_humanoid_v3(const std::string& id, const EnvOptions& options) {
  return std::make_unique<Humanoid>(id, options, Humanoid::HeightBounds::kExclusive);
}

struct Registration {
  const char* id;
  Factory factory;
};

// Several Gym versions of one task share a class where their dynamics, reward and defaults agree: v3 and v4 of
// Hopper, Walker2d and HalfCheetah, and v3 of Ant and Humanoid. Ant-v4 and Humanoid-v4 change the observation or
// the reward, and HumanoidStandup has no v3, so those ids are unknown here.
constexpr Registration kRegistry[] = {
    {"Hopper-v2", make<Hopper>},
    {"Hopper-v3", make<Hopper>},
    {"Hopper-v4", make<Hopper>},
    {"Walker2d-v2", make<Walker2d>},
    {"Walker2d-v3", make<Walker2d>},
    {"Walker2d-v4", make<Walker2d>},
    {"HalfCheetah-v2", make<HalfCheetah>},
    {"HalfCheetah-v3", make<HalfCheetah>},
    {"HalfCheetah-v4", make<HalfCheetah>},
    {"Ant-v2", make<Ant>},
    {"Ant-v3", make<Ant>},
    {"Humanoid-v2", make<Humanoid>},
    {"Humanoid-v3", make_humanoid_v3},
    {"HumanoidStandup-v2", make<HumanoidStandup>},
};

}  // namespace

std::unique_ptr<Env> make_env(const std::string& id, const EnvOptions& options) {
  for (const Registration& r : kRegistry) {
    if (id == r.id) return r.factory(id, options);
  }
  std::string known;
  for (const Registration& r : kRegistry) known += (known.empty() ? "" : ", ") + std::string(r.id);
  throw std::invalid_argument("unknown env '" + id + "' (known: " + known + ")");
}

std::vector<std::string> known_envs() {
  std::vector<std::string> ids;
  for (const Registration& r : kRegistry) ids.emplace_back(r.id);
  return ids;
}

}  // namespace es::env
