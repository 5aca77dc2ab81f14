#pragma once
// es-learner's loop: the same Agent as es-train, fed by es-replay through ReplaySource, publishing its acting
// weights to the actors through WeightPublisher every publish_every updates. It trains until the fleet's env steps
// — the transitions the replay has stored, summed over its restarts — reach config.steps. It evaluates every
// eval_every fleet steps on a thread of its own with a copy of the weights, so training does not stall for it.
// It writes the run directory es-train writes (config.toml, log.txt, train.csv, eval.csv, checkpoints/latest.ckpt
// with the agent; the replay's contents live in the replay's snapshot), plus fleet.csv (fleet_metrics.h).
// Weights are versioned by the update count + 1, as in es-train, so a resumed learner continues the versions
// its actors hold. Single-threaded apart from the evaluator.

#include <atomic>
#include <memory>
#include <string>

#include <spdlog/logger.h>
#include <zmq.hpp>

#include "common/run_dir.h"
#include "learner/agent.h"
#include "learner/async_evaluator.h"
#include "learner/fleet_metrics.h"
#include "learner/replay_source.h"
#include "learner/train_config.h"
#include "learner/train_metrics.h"
#include "learner/weight_publisher.h"

namespace es {

struct FleetConfig {
  std::string replay = "tcp://127.0.0.1:5556";  // es-replay's learner socket
  std::string weights_bind = "tcp://*:5557";
  int64_t publish_every = 100;  // updates between weight publishes
  int prefetch = ReplaySourceOptions{}.prefetch;  // sample requests in flight
  int batches_per_request = ReplaySourceOptions{}.batches_per_request;
  double replay_timeout_s = 5;  // a replay silent this long is presumed gone
  double fleet_every_s = 5;     // seconds between fleet.csv rows
};

class DistributedLearner {
 public:
  // Binds the weight publisher and, when resuming, loads the checkpoint. Throws on a bad config, a taken port or
  // a refused checkpoint.
  DistributedLearner(TrainConfig config, FleetConfig fleet, RunDir run, std::shared_ptr<spdlog::logger> log);
  ~DistributedLearner();
  // Trains until config.steps fleet env steps, or until *stop turns true (then checkpoints and returns early).
  void run(const std::atomic<bool>& stop);

 private:
  void count_env_steps();
  void publish();
  void evaluate_if_due();
  void record_evals(std::vector<EvalDone> done);
  void fleet_row();
  void save_checkpoint();
  // Returns the wall time of the runs this one resumes.
  double load_checkpoint(TrainWindow* window);

  TrainConfig config_;
  FleetConfig fleet_;
  RunDir run_;
  std::shared_ptr<spdlog::logger> log_;
  zmq::context_t context_{1};
  uint32_t env_digest_ = 0;  // of the run's env, kept in checkpoints
  ActionBox box_;
  std::unique_ptr<Agent> agent_;
  std::unique_ptr<ReplaySource> source_;
  std::unique_ptr<WeightPublisher> publisher_;
  std::unique_ptr<AsyncEvaluator> evaluator_;
  std::unique_ptr<TrainMetrics> metrics_;
  std::unique_ptr<FleetMetrics> fleet_metrics_;
  TransitionBatch batch_;
  std::vector<wire::EpisodeStat> episodes_;

  int64_t env_steps_ = 0;       // the fleet's, as the learner has counted them
  uint64_t last_inserted_ = 0;  // the replay's count they were last advanced from
  int64_t next_eval_ = 0;
  int64_t next_checkpoint_ = 0;
  double last_return_ = 0, last_eval_ = 0;
};

}  // namespace es
