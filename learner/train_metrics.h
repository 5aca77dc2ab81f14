#pragma once
// train.csv and eval.csv of a run: the learner reports every update and every evaluation here; a train row
// averages a window of --log-every updates (ensemble_std is the mean over the window's updates that measured it
// of each one's batch disagreement, the quantity of the paper's Figure 1; NaN if none did).

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "common/csv.h"
#include "common/dataset/reference_scores.h"
#include "learner/agent.h"
#include "learner/evaluator.h"

namespace es {

// The open window of train.csv: what the updates since the last row add up to. Checkpoints carry it, so a
// resumed run writes the rows an uninterrupted one would have.
struct TrainWindow {
  int64_t updates = 0, actor_updates = 0;
  int64_t disagreement_updates = 0;  // updates that measured ensemble_std (REDQ: its actor updates; others: all)
  int64_t start_env_steps = -1;      // -1 until the first update
  double critic_loss = 0, actor_loss = 0, q_mean = 0, ensemble_std = 0, update_s = 0;  // sums

  void save(BinaryWriter& w) const;
  // counts_disagreement false: a window saved before disagreement_updates existed, when every update measured it.
  void load(BinaryReader& r, bool counts_disagreement);
};

class TrainMetrics {
 public:
  // Fresh files, or with `resume` (where the checkpoint stands: its env step, or an offline run's update) the
  // existing ones continued from there, their rows past it dropped; wall_offset_s carries the earlier runs' wall
  // time forward, window their open train.csv window. With d4rl, eval.csv also has D4RL's normalized_score.
  TrainMetrics(const std::string& train_csv, const std::string& eval_csv, std::optional<CsvResume> resume,
               double wall_offset_s, const TrainWindow& window,
               std::optional<dataset::ReferenceScores> d4rl = std::nullopt);

  double wall_s() const;
  const TrainWindow& window() const { return window_; }
  // Rows of train.csv and eval.csv a resume dropped: what a process that died after its checkpoint had written.
  int64_t dropped_rows() const { return train_.dropped_rows() + eval_.dropped_rows(); }
  // Accumulates one update; writes a row when the window holds log_every updates.
  // update_s: the wall time of the update alone, so update cost is visible apart from env stepping.
  void add_update(const UpdateStats& stats, double update_s, int64_t env_steps, int64_t updates, int64_t log_every);
  // agent.update(batch), timed on its own, then add_update: one training step of any mode. Throws
  // TrainingDiverged (learner/divergence.h) on an update whose figures are not finite.
  void timed_update(Agent& agent, const TransitionBatch& batch, int64_t env_steps, int64_t log_every);
  void add_eval(const EvalResult& result, int64_t env_steps, int64_t updates);

 private:
  CsvWriter train_, eval_;
  std::chrono::steady_clock::time_point start_;
  double wall_offset_s_;
  TrainWindow window_;
  double window_start_s_;
  std::optional<dataset::ReferenceScores> d4rl_;
};

}  // namespace es
