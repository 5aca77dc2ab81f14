#pragma once
// Every setting of a training run, as one plain struct, and the --kebab-case flags that set it. es-train and
// es-learner share it; defaults come from the algorithm configs (Td3Config …), so each is written down once.

#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "actor/actor_loop.h"
#include "learner/sac.h"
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
  // With resume: go on from a checkpoint or replay snapshot that an env of another digest wrote (not saved in
  // config.toml: it is said once, for the resume that needs it).
  bool accept_env_change = false;
  std::string dataset;         // a D4RL-layout HDF5 file: train offline on it (steps = gradient steps)
  std::string save_replay;     // es-train: write the replay to this D4RL-layout file at the end (D4RL's *-replay sets)
  // Settings whose default depends on --algo start at a sentinel (0, or −1 where 0 is meaningful); finalize()
  // fills them from the algorithm's table (see kAlgoDefaults in train_config.cc).
  ExplorationConfig exploration{.start_steps = -1};
  int updates_per_step = 0;    // gradient updates per env step (UTD)
  // TD3's config also holds what every algorithm shares (critics, hidden, learning rates, γ, τ, ES, delay, threads).
  // Two learner threads by default: the update is most of a run's time, the machines this targets have two cores,
  // and any thread count trains the same bits.
  Td3Config td3{.critics = 0, .hidden = {0}, .policy_delay = 0, .bc_alpha = -1.0f, .cql = {.weight = -1.0f},
                .es = {.alpha = -1.0f}, .threads = 2};
  // Its own fields only: α, target entropy, target subset, MCQ's.
  SacConfig sac{.target_subset = -1, .mcq = {.lambda = -1.0f}};
  std::string es_std = "per-sample";
  bool es_population_std = false;
};

// Registers the flags (with defaults shown by --help) and a --config file option on app.
void add_train_flags(CLI::App& app, TrainConfig& config);
// Checks cross-field constraints and fills derived fields; throws std::invalid_argument naming the flag.
void finalize(TrainConfig& config);
// The offline algorithms (TD3+BC, SAC+BC, CQL(TD3+BC), MCQ): they need --dataset.
bool learns_from_data(const std::string& algo);
// Those that train on states normalized by the dataset's statistics, as TD3+BC does (MCQ's reference does not).
bool normalizes_states(const std::string& algo);
// The options every env of the run is made with.
env::EnvOptions env_options(const TrainConfig& config);

}  // namespace es
