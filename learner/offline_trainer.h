#pragma once
// The offline mode (es-train --dataset): the agent learns from a fixed D4RL-layout dataset and never acts to
// collect data. The dataset's transitions (d4rl.qlearning_dataset's, see common/dataset/qlearning.h) fill a ring
// buffer once; each gradient step samples it uniformly, as TD3+BC's reference does. With --algo td3bc, sacbc or cql
// states are normalized by the dataset's mean and std, and the evaluated policy sees its observations through the
// same map (plain td3 or sac on a dataset, offline baselines without cloning, see raw states).
// Evaluation is the online mode's (deterministic, seed + 100) every --eval-every gradient steps, and eval.csv adds
// D4RL's normalized score for the tasks D4RL has. Deterministic for a seed; a resumed run continues bit for bit.

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>

#include <spdlog/logger.h>

#include "common/dataset/qlearning.h"
#include "common/run_dir.h"
#include "learner/agent.h"
#include "learner/train_config.h"
#include "learner/train_metrics.h"
#include "replay/ring_buffer.h"
#include "replay/sampler.h"

namespace es {

class OfflineTrainer {
 public:
  // Reads and checks the dataset against the env (dimensions, action box, finite values); throws naming the
  // file and what is wrong.
  OfflineTrainer(TrainConfig config, RunDir run, std::shared_ptr<spdlog::logger> log);
  ~OfflineTrainer();
  // Trains until config.steps gradient steps, or until *stop turns true (then checkpoints and returns early).
  void run(const std::atomic<bool>& stop);

 private:
  // The acting policy: the agent's, seeing observations through the dataset's normalization when it has one.
  Policy policy() const;
  void evaluate_now();
  void save_checkpoint();
  double load_checkpoint(TrainWindow* window);

  TrainConfig config_;
  RunDir run_;
  std::shared_ptr<spdlog::logger> log_;
  std::unique_ptr<env::Env> eval_env_;
  ActionBox box_;
  // The dataset's transitions, as the agent trains on them (normalized states under TD3+BC).
  struct Data {
    RingBuffer transitions;
    std::optional<dataset::StateNormalizer> normalizer;
    uint32_t crc;  // of the transitions as read: a resume must find the same dataset
  };
  static Data load_data(const TrainConfig& config, const env::EnvSpec& spec, const ActionBox& box);

  Data data_;
  UniformSampler sampler_;
  std::unique_ptr<Agent> agent_;
  std::unique_ptr<TrainMetrics> metrics_;
  TransitionBatch batch_;
  double last_eval_ = 0.0;
  int64_t checkpointed_at_ = -1;  // the update the checkpoint on disk holds
};

}  // namespace es
