#include "common/env/env.h"

#include <stdexcept>

#include "common/env/hopper.h"

namespace es::env {
namespace {

using Factory = std::unique_ptr<Env> (*)(const std::string& id, const EnvOptions& options);

template <class Task>
std::unique_ptr<Env> make(const std::string& id, const EnvOptions& options) {
  return std::make_unique<Task>(id, options);
}

struct Registration {
  const char* id;
  Factory factory;
};

// Gym's v3 and v4 Hopper keep v2's dynamics, reward and defaults, so all three names build the same task.
constexpr Registration kRegistry[] = {
    {"Hopper-v2", make<Hopper>},
    {"Hopper-v3", make<Hopper>},
    {"Hopper-v4", make<Hopper>},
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
