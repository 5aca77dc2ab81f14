#include "learner/offline_trainer.h"

#include <stdexcept>
#include <string>
#include <vector>

#include "common/binary_io.h"
#include "common/policy_file.h"
#include "common/progress.h"
#include "learner/agent_factory.h"
#include "learner/checkpoint.h"
#include "learner/evaluator.h"

namespace es {
namespace {

// Version 2 added the env digest (version 1 is still read).
constexpr CheckpointFormat kCheckpoint{"ESOFFLIN", 2, 1, 2};

uint32_t crc_of(const TransitionBatch& t) {
  uint32_t crc = 0;
  for (const Matrix* m : {&t.obs, &t.action, &t.reward, &t.next_obs, &t.terminated})
    crc = crc32(m->data(), sizeof(float) * static_cast<size_t>(m->size()), crc);
  return crc;
}

// Actions outside the env's box mean the data was recorded on another task (or scaled otherwise): refused.
void check_actions(const std::string& path, const TransitionBatch& t, const ActionBox& box) {
  for (Eigen::Index j = 0; j < t.size(); ++j)
    for (int i = 0; i < box.dim(); ++i)
      if (t.action(i, j) < box.low[i] || t.action(i, j) > box.high[i])
        throw std::runtime_error("dataset " + path + ": action " + std::to_string(i) + " of transition " +
                                 std::to_string(j) + " is " + std::to_string(t.action(i, j)) +
                                 ", outside the env's action box [" + std::to_string(box.low[i]) + ", " +
                                 std::to_string(box.high[i]) + "]");
}

// Hopper-v2 and Hopper-v3 are one task (the ids es-rl accepts for a family share its semantics).
std::string task_family(const std::string& env_id) { return env_id.substr(0, env_id.rfind("-v")); }

}  // namespace

OfflineTrainer::Data OfflineTrainer::load_data(const TrainConfig& config, const env::EnvSpec& spec,
                                               const ActionBox& box) {
  // The file's rows are dropped once paired into transitions: at most two copies of the data are alive at once.
  TransitionBatch t = [&] {
    const dataset::D4rlData rows = dataset::read_d4rl(config.dataset, spec.obs_dim, spec.act_dim);
    if (!rows.env_id.empty() && task_family(rows.env_id) != task_family(spec.id))
      throw std::runtime_error("dataset " + config.dataset + " was recorded in " + rows.env_id + ", not in --env " +
                               spec.id);
    return dataset::qlearning_transitions(rows, spec.max_episode_steps);
  }();
  check_actions(config.dataset, t, box);
  if (t.size() < config.batch_size)
    throw std::runtime_error("dataset " + config.dataset + ": " + std::to_string(t.size()) +
                             " transitions, fewer than one --batch-size of " + std::to_string(config.batch_size));
  Data data{.transitions = RingBuffer(spec.obs_dim, spec.act_dim, t.size()), .normalizer = {}, .crc = crc_of(t)};
  if (normalizes_states(config.algo)) {
    data.normalizer = dataset::StateNormalizer::fit(t.obs);
    data.normalizer->apply(t.obs);
    data.normalizer->apply(t.next_obs);
  }
  data.transitions.add(t);
  return data;
}

OfflineTrainer::OfflineTrainer(TrainConfig config, RunDir run, std::shared_ptr<spdlog::logger> log)
    : config_(std::move(config)),
      run_(std::move(run)),
      log_(std::move(log)),
      eval_env_(env::make_env(config_.env, env_options(config_))),
      box_(eval_env_->spec().action_low, eval_env_->spec().action_high),
      data_(load_data(config_, eval_env_->spec(), box_)),
      sampler_(Rng::derive(config_.seed, 2).next_u64()),
      agent_(make_agent(config_, eval_env_->spec().obs_dim, box_)) {
  const bool resume = resumes_from_checkpoint(config_, run_.checkpoint("latest.ckpt"), *log_);
  TrainWindow window;
  const double wall_offset_s = resume ? load_checkpoint(&window) : 0.0;
  const auto resumed_at =
      resume ? std::optional(CsvResume{"updates", static_cast<double>(agent_->updates())}) : std::nullopt;
  metrics_ = std::make_unique<TrainMetrics>(run_.file("train.csv"), run_.file("eval.csv"), resumed_at,
                                            wall_offset_s, window, dataset::d4rl_reference(config_.env));
  if (metrics_->dropped_rows() > 0)
    log_->warn("dropped {} rows of train.csv and eval.csv past the checkpoint's update {}", metrics_->dropped_rows(),
               agent_->updates());
}

OfflineTrainer::~OfflineTrainer() = default;

Policy OfflineTrainer::policy() const {
  Policy policy = make_policy(*agent_, box_);
  if (data_.normalizer) policy.normalize_inputs(data_.normalizer->mean, data_.normalizer->scale);
  return policy;
}

void OfflineTrainer::evaluate_now() {
  Policy policy = this->policy();
  const EvalResult r = evaluate(*eval_env_, policy, config_.eval_episodes, config_.seed + 100);
  metrics_->add_eval(r, 0, agent_->updates());
  last_eval_ = r.return_mean;
  log_->debug("eval at {} updates: return {:.1f} ± {:.1f} over {} episodes", agent_->updates(), r.return_mean,
              r.return_std, config_.eval_episodes);
}

void OfflineTrainer::run(const std::atomic<bool>& stop) {
  log_->info("training {} offline with {} (K={}, es-alpha={}, bc-alpha={}, cql-weight={}, mcq-lambda={}) for {} "
             "gradient steps in {}",
             config_.env, config_.algo, config_.td3.critics, config_.td3.es.alpha, config_.td3.bc_alpha,
             config_.td3.cql.weight, config_.sac.mcq.lambda, config_.steps, run_.root().string());
  log_->info("dataset {}: {} transitions{}", config_.dataset, data_.transitions.size(),
             data_.normalizer ? ", states normalized by their mean and std" : "");
  ProgressLine progress(config_.steps);
  if (agent_->updates() == 0) evaluate_now();
  const int64_t first = agent_->updates();
  const double start_wall = metrics_->wall_s();
  while (agent_->updates() < config_.steps && !stop.load(std::memory_order_relaxed)) {
    data_.transitions.gather(sampler_.sample(data_.transitions.size(), config_.batch_size), &batch_);
    metrics_->timed_update(*agent_, batch_, 0, config_.log_every);
    const int64_t u = agent_->updates();
    if (u % config_.eval_every == 0) evaluate_now();
    if (config_.checkpoint_every > 0 && u % config_.checkpoint_every == 0) save_checkpoint();
    progress.update(u, last_eval_, last_eval_,
                    static_cast<double>(u - first) / std::max(metrics_->wall_s() - start_wall, 1e-9));
  }
  progress.finish();
  if (checkpointed_at_ != agent_->updates()) save_checkpoint();
  if (stop.load())
    log_->warn("interrupted at {} updates; resume with --resume {}", agent_->updates(), run_.root().string());
  else
    log_->info("done: {} updates, last eval {:.1f}", agent_->updates(), last_eval_);
}

// The offline checkpoint's parts: agent | sampler | the dataset's identity | train.csv window. The dataset itself
// is read again on resume (it is the input, not state), and must be the one trained on.
void OfflineTrainer::save_checkpoint() {
  const Policy policy = this->policy();  // first: it refuses a diverged agent before anything is written
  const auto parts = [&](BinaryWriter& w) {
    agent_->save(w);
    sampler_.save(w);
    w.pod<int64_t>(data_.transitions.size());
    w.pod<uint32_t>(data_.crc);
    metrics_->window().save(w);
  };
  write_checkpoint(run_.checkpoint("latest.ckpt"), kCheckpoint, config_, eval_env_->spec().digest, metrics_->wall_s(),
                   parts);
  write_policy_file(run_.checkpoint("policy.bin"), config_.env, policy);
  checkpointed_at_ = agent_->updates();
  log_->debug("checkpoint written at {} updates", checkpointed_at_);
  log_->flush();
}

double OfflineTrainer::load_checkpoint(TrainWindow* window) {
  const std::string path = run_.checkpoint("latest.ckpt");
  const auto parts = [&](BinaryReader& r, uint32_t) {
    agent_->load(r);
    sampler_.load(r);
    const auto transitions = r.pod<int64_t>("dataset size");
    const auto crc = r.pod<uint32_t>("dataset checksum");
    if (transitions != data_.transitions.size() || crc != data_.crc)
      r.fail("the run trained on another dataset (" + std::to_string(transitions) + " transitions) than " +
             config_.dataset + " (" + std::to_string(data_.transitions.size()) + ")");
    window->load(r, /*counts_disagreement=*/true);
  };
  const double wall_s = read_checkpoint(path, kCheckpoint, config_, eval_env_->spec().digest, *log_, parts);
  checkpointed_at_ = agent_->updates();
  log_->info("resumed from {} at {} updates", path, agent_->updates());
  return wall_s;
}

}  // namespace es
