#pragma once
// Every setting of a training run, as one plain struct, and the --kebab-case flags that set it. es-train and
// es-learner share it; defaults come from the algorithm configs (Td3Config …), so each is written down once.

#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "actor/actor_loop.h"
#include "learner/td3.h"

namespace es {

struct TrainConfig {
  std::string env = "Hopper-v2";
  std::string algo = "td3";
  std::string model_dir;       // empty: $ES_MODEL_DIR or the built-in models
  bool contact_forces = false;
  int64_t steps = 1'000'000;
  uint64_t seed = 0;
  int64_t eval_every = 5000;
  int eval_episodes = 10;
  int batch_size = 256;
  int64_t buffer_size = 1'000'000;
  int64_t log_every = 1000;    // updates per train.csv row (each row averages its window)
  int64_t checkpoint_every = 100'000;
  std::string run_dir;         // empty: runs/<env>-<algo>-s<seed>
  std::string resume;          // a run directory to continue
  ExplorationConfig exploration;
  Td3Config td3{.es = {.alpha = 0.2f}};  // ES on by default; --es-alpha 0 is plain K-critic TD3
  std::string es_std = "per-sample";
  bool es_population_std = false;
};

// Registers the flags (with defaults shown by --help) and a --config file option on app.
void add_train_flags(CLI::App& app, TrainConfig& config);
// Checks cross-field constraints and fills derived fields; throws std::invalid_argument naming the flag.
void finalize(TrainConfig& config);
// The options every env of the run is made with.
env::EnvOptions env_options(const TrainConfig& config);

}  // namespace es
