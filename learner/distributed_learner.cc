#include "learner/distributed_learner.h"

#include "common/policy_file.h"

#include <chrono>

#include "common/progress.h"
#include "learner/agent_factory.h"
#include "learner/checkpoint.h"
#include "learner/divergence.h"

namespace es {
namespace {

using Clock = std::chrono::steady_clock;

// Version 2 added the open train.csv window; 3 its count of updates that measured the disagreement; 4 the env
// digest (versions 2 and 3 are still read).
constexpr CheckpointFormat kCheckpoint{"ESLEARN", 4, 2, 4};

// The first multiple of every above steps.
int64_t next_multiple(int64_t steps, int64_t every) { return (steps / every + 1) * every; }

}  // namespace

DistributedLearner::DistributedLearner(TrainConfig config, FleetConfig fleet, RunDir run,
                                       std::shared_ptr<spdlog::logger> log)
    : config_(std::move(config)), fleet_(std::move(fleet)), run_(std::move(run)), log_(std::move(log)) {
  if (fleet_.publish_every < 1) throw std::invalid_argument("--publish-every must be positive");
  if (!(fleet_.fleet_every_s > 0)) throw std::invalid_argument("--fleet-every must be positive");
  auto eval_env = env::make_env(config_.env, env_options(config_));
  const env::EnvSpec spec = eval_env->spec();
  env_digest_ = spec.digest;
  box_ = ActionBox(spec.action_low, spec.action_high);
  agent_ = make_agent(config_, spec.obs_dim, box_);
  const wire::Identity me{.role = wire::ROLE_LEARNER,
                          .peer_id = "learner",
                          .env_id = config_.env,
                          .obs_dim = spec.obs_dim,
                          .act_dim = spec.act_dim,
                          .algo = config_.algo,
                          .env_digest = spec.digest};
  source_ = std::make_unique<ReplaySource>(
      context_, fleet_.replay, me,
      ReplaySourceOptions{
          .prefetch = fleet_.prefetch,
          .batches_per_request = fleet_.batches_per_request,
          .samples_per_insert = static_cast<double>(config_.batch_size) * config_.updates_per_step,
          .before_wait = [this] { agent_->rest(); },  // a learner short of data leaves the cores to the actors
          .connection = {.silence_s = fleet_.replay_timeout_s}},
      log_);
  publisher_ =
      std::make_unique<WeightPublisher>(context_, fleet_.weights_bind, me, layer_widths(agent_->policy_spec()), log_);
  evaluator_ = std::make_unique<AsyncEvaluator>(std::move(eval_env), make_policy(*agent_, box_), config_.eval_episodes,
                                                config_.seed + 100);
  const bool resume = resumes_from_checkpoint(config_, run_.checkpoint("latest.ckpt"), *log_);
  TrainWindow window;
  const double wall_offset_s = resume ? load_checkpoint(&window) : 0.0;
  const auto resumed_at = resume ? std::optional(env_steps_) : std::nullopt;
  metrics_ = std::make_unique<TrainMetrics>(run_.file("train.csv"), run_.file("eval.csv"),
                                            resume_at_env_step(resumed_at), wall_offset_s, window);
  fleet_metrics_ = std::make_unique<FleetMetrics>(run_.file("fleet.csv"), resumed_at);
  if (const int64_t dropped = metrics_->dropped_rows() + fleet_metrics_->dropped_rows(); dropped > 0)
    log_->warn("dropped {} rows of train.csv, eval.csv and fleet.csv past the checkpoint's fleet step {}: the "
               "learner that wrote them died after it", dropped, env_steps_);
  next_eval_ = env_steps_ == 0 ? 0 : next_multiple(env_steps_, config_.eval_every);
  if (config_.checkpoint_every > 0) next_checkpoint_ = next_multiple(env_steps_, config_.checkpoint_every);
}

DistributedLearner::~DistributedLearner() = default;

void DistributedLearner::count_env_steps() {
  if (!source_->has_stats()) return;
  const uint64_t inserted = source_->stats().inserted();
  // A restarted replay counts from its snapshot (or from zero): its inserts are counted from there.
  if (inserted > last_inserted_) env_steps_ += static_cast<int64_t>(inserted - last_inserted_);
  last_inserted_ = inserted;
}

void DistributedLearner::publish() {
  const auto version = static_cast<uint64_t>(agent_->updates()) + 1;
  if (version <= publisher_->version()) return;
  const auto p = finite_policy_params(*agent_);
  publisher_->publish(version, agent_->updates(), {p.data(), static_cast<size_t>(p.size())});
}

void DistributedLearner::record_evals(std::vector<EvalDone> done) {
  for (const EvalDone& d : done) {
    metrics_->add_eval(d.result, d.env_steps, d.updates);
    last_eval_ = d.result.return_mean;
    log_->debug("eval at {} steps, {} updates: return {:.1f} ± {:.1f} over {} episodes", d.env_steps, d.updates,
                d.result.return_mean, d.result.return_std, config_.eval_episodes);
  }
}

void DistributedLearner::evaluate_if_due() {
  std::vector<EvalDone> done;
  while (auto d = evaluator_->poll()) done.push_back(*d);
  record_evals(std::move(done));
  if (env_steps_ < next_eval_) return;
  const auto p = finite_policy_params(*agent_);
  evaluator_->submit({p.data(), static_cast<size_t>(p.size())}, env_steps_, agent_->updates());
  next_eval_ = next_multiple(env_steps_, config_.eval_every);
}

void DistributedLearner::fleet_row() {
  source_->take_episodes(&episodes_);
  if (!episodes_.empty()) last_return_ = episodes_.back().episode_return();
  fleet_metrics_->add_episodes(episodes_);
  episodes_.clear();
  const wire::ReplayStats* replay = source_->has_stats() ? &source_->stats() : nullptr;
  fleet_metrics_->row({.wall_s = metrics_->wall_s(),
                       .env_steps = env_steps_,
                       .updates = agent_->updates(),
                       .published_version = publisher_->version(),
                       .learner_wait_s = source_->wait_s()},
                      replay);
  if (!replay) return;
  for (const wire::ActorStats& a : replay->actors())
    log_->debug("{}: {} env steps, {} transitions stored, policy version {} (published {}), ack wait {:.1f} s, "
                "{} batches lost, last seen {:.1f} s ago",
                a.peer_id(), a.env_steps(), a.transitions(), a.policy_version(), publisher_->version(),
                a.ack_wait_s(), a.lost_batches(), a.last_seen_s());
}

void DistributedLearner::run(const std::atomic<bool>& stop) {
  log_->info("training {} with {} (K={}, es-alpha={}) for {} fleet env steps in {}; samples from es-replay at {}, "
             "weights published on {}",
             config_.env, config_.algo, config_.td3.critics, config_.td3.es.alpha, config_.steps,
             run_.root().string(), fleet_.replay, publisher_->endpoint());
  publish();
  evaluate_if_due();
  ProgressLine progress(config_.steps);
  const int64_t first_steps = env_steps_;
  const double start_wall = metrics_->wall_s();
  const auto fleet_every =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(fleet_.fleet_every_s));
  auto next_row = Clock::now();
  while (env_steps_ < config_.steps && !stop.load(std::memory_order_relaxed)) {
    publisher_->poll();
    const bool got = source_->next(config_.batch_size, &batch_);
    count_env_steps();
    if (got) {
      metrics_->timed_update(*agent_, batch_, env_steps_, config_.log_every);
      if (agent_->updates() % fleet_.publish_every == 0) publish();
      fleet_metrics_->observe(publisher_->version(), agent_->updates(), source_->stats());
    }
    evaluate_if_due();
    if (config_.checkpoint_every > 0 && env_steps_ >= next_checkpoint_) {
      save_checkpoint();
      next_checkpoint_ = next_multiple(env_steps_, config_.checkpoint_every);
    }
    if (Clock::now() >= next_row) {
      fleet_row();
      next_row = Clock::now() + fleet_every;
    }
    progress.update(env_steps_, last_return_, last_eval_,
                    static_cast<double>(env_steps_ - first_steps) / std::max(metrics_->wall_s() - start_wall, 1e-9));
  }
  progress.finish();
  publish();
  record_evals(evaluator_->finish());
  if (evaluator_->skipped() > 0)
    log_->warn("{} evaluations were skipped: one took longer than --eval-every env steps of training",
               evaluator_->skipped());
  fleet_row();
  save_checkpoint();
  if (stop.load()) {
    log_->warn("interrupted at {} fleet env steps; resume with --resume {}", env_steps_, run_.root().string());
    return;
  }
  // Said after the checkpoint: a learner that dies before saying it leaves its actors held, as any crash does.
  wire::RunFinished done;
  done.set_learner_updates(static_cast<uint64_t>(agent_->updates()));
  done.set_env_steps(static_cast<uint64_t>(env_steps_));
  source_->finish(done, fleet_.replay_timeout_s);
  log_->info("done: {} fleet env steps, {} updates, last eval {:.1f}", env_steps_, agent_->updates(), last_eval_);
}

// es-learner's checkpoint parts: agent | fleet env steps | the replay's insert count they were counted to |
// the open train.csv window.
void DistributedLearner::save_checkpoint() {
  // An evaluation still running would die with a killed learner, and a resumed one would not run it again (its step
  // is not past the checkpoint's): its row is written first, so the rows up to a checkpoint are all there.
  record_evals(evaluator_->finish());
  const Policy policy = make_policy(*agent_, box_);  // first: it refuses a diverged agent before anything is written
  const auto parts = [&](BinaryWriter& w) {
    agent_->save(w);
    w.pod<int64_t>(env_steps_);
    w.pod<uint64_t>(last_inserted_);
    metrics_->window().save(w);
  };
  write_checkpoint(run_.checkpoint("latest.ckpt"), kCheckpoint, config_, env_digest_, metrics_->wall_s(), parts);
  write_policy_file(run_.checkpoint("policy.bin"), config_.env, policy);
  log_->debug("checkpoint written at {} fleet env steps", env_steps_);
  log_->flush();  // the log's last checkpoint line must survive a crash, as the checkpoint does
}

double DistributedLearner::load_checkpoint(TrainWindow* window) {
  const std::string path = run_.checkpoint("latest.ckpt");
  const auto parts = [&](BinaryReader& r, uint32_t version) {
    agent_->load(r);
    env_steps_ = r.pod<int64_t>("fleet env steps");
    last_inserted_ = r.pod<uint64_t>("replay inserted");
    window->load(r, /*counts_disagreement=*/version >= 3);
  };
  const double wall_s = read_checkpoint(path, kCheckpoint, config_, env_digest_, *log_, parts);
  log_->info("resumed from {} at {} fleet env steps, {} updates", path, env_steps_, agent_->updates());
  return wall_s;
}

}  // namespace es
