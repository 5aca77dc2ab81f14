#include "learner/trainer.h"

#include <numeric>

#include "actor/dataset_recorder.h"
#include "common/policy_file.h"
#include "common/progress.h"
#include "learner/agent_factory.h"
#include "learner/checkpoint.h"
#include "learner/divergence.h"

namespace es {
namespace {

// Version 2 added the actor's episodes in progress and the open train.csv window; 3 the window's count of updates
// that measured the disagreement; 4 the env digest. Versions 2 and 3 are still read (in 2, every update measured
// the disagreement).
constexpr CheckpointFormat kCheckpoint{"ESTRAIN", 4, 2, 4};

}  // namespace

// The learner's current actor as a PolicySource; its version is the count of actor steps + 1 (1 = initial
// weights), so that the actor copies the weights only when they have changed.
class Trainer::AgentPolicySource final : public PolicySource {
 public:
  explicit AgentPolicySource(const Agent& agent) : agent_(agent) {}
  std::optional<uint64_t> latest(uint64_t have_version, std::vector<float>* params) override {
    const auto version = static_cast<uint64_t>(agent_.policy_updates()) + 1;
    if (version <= have_version) return std::nullopt;
    const auto p = finite_policy_params(agent_);
    params->assign(p.data(), p.data() + p.size());
    return version;
  }

 private:
  const Agent& agent_;
};

Trainer::Trainer(TrainConfig config, RunDir run, std::shared_ptr<spdlog::logger> log)
    : config_(std::move(config)),
      run_(std::move(run)),
      log_(std::move(log)),
      eval_env_(env::make_env(config_.env, env_options(config_))),
      box_(eval_env_->spec().action_low, eval_env_->spec().action_high),
      agent_(make_agent(config_, eval_env_->spec().obs_dim, box_)),
      policy_source_(std::make_unique<AgentPolicySource>(*agent_)),
      replay_(eval_env_->spec().obs_dim, eval_env_->spec().act_dim, config_.buffer_size,
              Rng::derive(config_.seed, 2).next_u64()) {
  actor_ = std::make_unique<ActorLoop>(env::make_env(config_.env, env_options(config_)), make_policy(*agent_, box_),
                                       config_.exploration, Rng::derive(config_.seed, 0).next_u64());
  const bool resume = resumes_from_checkpoint(config_, run_.checkpoint("latest.ckpt"), *log_);
  TrainWindow window;
  const double wall_offset_s = resume ? load_checkpoint(&window) : 0.0;
  const auto resumed_at = resume ? std::optional(actor_->steps()) : std::nullopt;
  metrics_ = std::make_unique<TrainMetrics>(run_.file("train.csv"), run_.file("eval.csv"),
                                            resume_at_env_step(resumed_at), wall_offset_s, window);
  if (metrics_->dropped_rows() > 0)
    log_->warn("dropped {} rows of train.csv and eval.csv past the checkpoint's step {}: the run that wrote them "
               "died after it, and this one writes those steps again", metrics_->dropped_rows(), actor_->steps());
}

Trainer::~Trainer() = default;

void Trainer::evaluate_now() {
  Policy policy = make_policy(*agent_, box_);
  const EvalResult r = evaluate(*eval_env_, policy, config_.eval_episodes, config_.seed + 100);
  metrics_->add_eval(r, actor_->steps(), agent_->updates());
  last_eval_ = r.return_mean;
  log_->debug("eval at {} steps: return {:.1f} ± {:.1f} over {} episodes", actor_->steps(), r.return_mean,
              r.return_std, config_.eval_episodes);
}

void Trainer::run(const std::atomic<bool>& stop) {
  log_->info("training {} with {} (K={}, es-alpha={}) for {} steps in {}", config_.env, config_.algo,
             config_.td3.critics, config_.td3.es.alpha, config_.steps, run_.root().string());
  ProgressLine progress(config_.steps);
  if (actor_->steps() == 0) evaluate_now();
  double last_return = 0.0;
  const int64_t first_step = actor_->steps();
  const double start_wall = metrics_->wall_s();
  while (actor_->steps() < config_.steps && !stop.load(std::memory_order_relaxed)) {
    actor_->sync(*policy_source_);
    for (const EpisodeEnd& end : actor_->step(replay_)) last_return = end.episode_return;
    const int64_t t = actor_->steps();
    for (int u = 0; t > config_.exploration.start_steps && u < config_.updates_per_step; ++u) {
      if (!replay_.next(config_.batch_size, &batch_)) break;
      metrics_->timed_update(*agent_, batch_, t, config_.log_every);
    }
    if (t % config_.eval_every == 0) evaluate_now();
    if (config_.checkpoint_every > 0 && t % config_.checkpoint_every == 0) save_checkpoint();
    progress.update(t, last_return, last_eval_,
                    static_cast<double>(t - first_step) / std::max(metrics_->wall_s() - start_wall, 1e-9));
  }
  progress.finish();
  if (checkpointed_at_ != actor_->steps()) save_checkpoint();
  if (!config_.save_replay.empty() && !stop.load()) save_replay();
  if (stop.load())
    log_->warn("interrupted at {} steps; resume with --resume {}", actor_->steps(), run_.root().string());
  else log_->info("done: {} steps, {} updates, last eval {:.1f}", actor_->steps(), agent_->updates(), last_eval_);
}

// The replay as a D4RL dataset. One env fills it, so oldest-first is step order: observations[i+1] is row i's
// successor wherever row i did not end its episode, as d4rl.qlearning_dataset assumes.
void Trainer::save_replay() {
  const RingBuffer& buffer = replay_.buffer();
  std::vector<int64_t> all(static_cast<size_t>(buffer.size()));
  std::iota(all.begin(), all.end(), 0);
  TransitionBatch rows;
  buffer.gather(all, &rows);
  DatasetRecorder recorder(config_.env, buffer.obs_dim(), buffer.act_dim(), rows.size());
  recorder.add(rows);
  dataset::write_d4rl(config_.save_replay, recorder.data());
  log_->info("replay written to {}: {} rows", config_.save_replay, rows.size());
}

// es-train's checkpoint parts: agent | replay | actor (counters, Rng, episodes in progress) | train.csv window.
// Everything the loop carries from one step to the next, so a resumed run continues as if never stopped.
void Trainer::save_checkpoint() {
  const Policy policy = make_policy(*agent_, box_);  // first: it refuses a diverged agent before anything is written
  const auto parts = [&](BinaryWriter& w) {
    agent_->save(w);
    replay_.save(w);
    actor_->save(w);
    metrics_->window().save(w);
  };
  write_checkpoint(run_.checkpoint("latest.ckpt"), kCheckpoint, config_, eval_env_->spec().digest, metrics_->wall_s(),
                   parts);
  write_policy_file(run_.checkpoint("policy.bin"), config_.env, policy);
  checkpointed_at_ = actor_->steps();
  log_->debug("checkpoint written at {} steps", checkpointed_at_);
  log_->flush();  // the log's last checkpoint line must survive a crash, as the checkpoint does
}

double Trainer::load_checkpoint(TrainWindow* window) {
  const std::string path = run_.checkpoint("latest.ckpt");
  int restarted = 0;
  const auto parts = [&](BinaryReader& r, uint32_t version) {
    agent_->load(r);
    replay_.load(r);
    restarted = actor_->load(r);
    window->load(r, /*counts_disagreement=*/version >= 3);
  };
  const double wall_s = read_checkpoint(path, kCheckpoint, config_, eval_env_->spec().digest, *log_, parts);
  checkpointed_at_ = actor_->steps();
  log_->info("resumed from {} at {} steps, {} updates", path, actor_->steps(), agent_->updates());
  if (restarted > 0)
    log_->warn("the episode in progress did not replay to the saved state (another model or MuJoCo build?): it "
               "starts afresh, so this run no longer matches an uninterrupted one bit for bit");
  return wall_s;
}

}  // namespace es
