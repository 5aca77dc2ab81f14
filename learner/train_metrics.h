#pragma once
// train.csv and eval.csv of a run: the learner reports every update and every evaluation here; a train row
// averages a window of --log-every updates (ensemble_std is the mean over the window of each update's batch
// disagreement, the quantity of the paper's Figure 1).

#include <chrono>
#include <cstdint>
#include <string>

#include "common/csv.h"
#include "learner/agent.h"
#include "learner/evaluator.h"

namespace es {

class TrainMetrics {
 public:
  // Appends to existing files when resuming; wall_offset_s carries the earlier runs' wall time forward.
  TrainMetrics(const std::string& train_csv, const std::string& eval_csv, bool resume, double wall_offset_s);

  double wall_s() const;
  // Accumulates one update; writes a row when the window holds log_every updates.
  // update_s: the wall time of the update alone, so update cost is visible apart from env stepping.
  void add_update(const UpdateStats& stats, double update_s, int64_t env_steps, int64_t updates, int64_t log_every);
  void add_eval(const EvalResult& result, int64_t env_steps, int64_t updates);

 private:
  CsvWriter train_, eval_;
  std::chrono::steady_clock::time_point start_;
  double wall_offset_s_;
  // The open window.
  int64_t n_ = 0, actor_n_ = 0;
  double critic_loss_ = 0, actor_loss_ = 0, q_mean_ = 0, ensemble_std_ = 0, update_s_ = 0;
  double window_start_s_ = 0;
  int64_t window_start_steps_ = -1;
};

}  // namespace es
