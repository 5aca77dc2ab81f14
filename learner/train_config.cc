#include "learner/train_config.h"

#include <cmath>
#include <stdexcept>

namespace es {

void add_train_flags(CLI::App& app, TrainConfig& c) {
  app.set_config("--config", "", "Read flags from a TOML file (e.g. a run's config.toml); command-line flags win");
  app.add_option("--env", c.env, "Environment id (Hopper-v2, ...)")->capture_default_str();
  app.add_option("--algo", c.algo, "Algorithm: td3, sac, redq; offline (with --dataset): td3bc, sacbc, cql, mcq")
      ->capture_default_str()->check(CLI::IsMember({"td3", "sac", "redq", "td3bc", "sacbc", "cql", "mcq"}));
  app.add_option("--model-dir", c.model_dir, "Directory of MJCF models (default: $ES_MODEL_DIR or built-in)");
  app.add_flag("--contact-forces", c.contact_forces, "Compute cfrc_ext (MuJoCo-1.50-era v2); off = mujoco-py 2.x");
  app.add_option("--steps", c.steps, "Total env steps (with --dataset: gradient steps)")->capture_default_str();
  app.add_option("--save-replay", c.save_replay,
                 "At the end of the run, write its replay (oldest first, in step order) as a D4RL-layout HDF5 "
                 "file: a *-replay dataset");
  app.add_option("--dataset", c.dataset,
                 "Train offline on this D4RL-layout HDF5 file; --steps, --eval-every and --checkpoint-every then "
                 "count gradient steps");
  app.add_option("--start-steps", c.exploration.start_steps,
                 "Uniform random actions (and no updates) for this many steps; -1: td3 25000, sac 10000, redq 5000")
      ->capture_default_str();
  app.add_option("--utd", c.updates_per_step, "Gradient updates per env step; 0: td3/sac 1, redq 20")
      ->capture_default_str();
  app.add_option("--seed", c.seed, "Seed of every random stream in the run")->capture_default_str()
      ->check(CLI::Validator([](std::string& v) { return v.starts_with('-') ? "must be non-negative" : ""; },
                             "UINT64"));
  app.add_option("--eval-every", c.eval_every, "Env steps between evaluations")->capture_default_str();
  app.add_option("--eval-episodes", c.eval_episodes, "Deterministic episodes per evaluation")->capture_default_str();
  app.add_option("--run-dir", c.run_dir, "Run directory (default runs/<env>-<algo>-s<seed>)");
  app.add_option("--resume", c.resume, "Continue the run in this directory from its checkpoint");
  app.add_flag("--accept-env-change", c.accept_env_change,
               "With --resume: go on although the env (its model file, options or MuJoCo build) differs from the one "
               "that wrote the checkpoint and the replay snapshot")
      ->configurable(false);
  app.add_option("--batch-size", c.batch_size, "Minibatch size")->capture_default_str();
  app.add_option("--buffer-size", c.buffer_size, "Replay capacity (transitions); a --dataset run holds all its rows")
      ->capture_default_str();
  app.add_option("--log-every", c.log_every, "Updates per train.csv row")->capture_default_str();
  app.add_option("--checkpoint-every", c.checkpoint_every, "Env steps between checkpoints (0: only at the end)")
      ->capture_default_str();
  app.add_option("--expl-noise", c.exploration.noise_std, "Exploration noise std (x action half-range)")
      ->capture_default_str();
  app.add_option("--critics", c.td3.critics, "Critics in the ensemble, K >= 2; 0: td3/sac 2, redq 10")
      ->capture_default_str();
  app.add_option("--es-alpha", c.td3.es.alpha,
                 "ES penalty weight alpha, 0 = plain min-of-K target; -1: td3/sac 0.2, redq 0")->capture_default_str();
  app.add_option("--es-std", c.es_std, "per-sample (paper Eq. 3) or batch-mean (authors' code)")->capture_default_str()
      ->check(CLI::IsMember({"per-sample", "batch-mean"}));
  app.add_flag("--es-population-std", c.es_population_std, "Divide the ensemble variance by K instead of K-1");
  app.add_option("--threads", c.td3.threads,
                 "Learner threads sharing each update (any count trains the same bits)")->capture_default_str();
  app.add_option("--hidden", c.td3.hidden, "Hidden layer widths of actor and critics; 0: 256,256, mcq 400,400,400")
      ->capture_default_str()->delimiter(',');
  app.add_option("--actor-lr", c.td3.actor_lr, "Actor Adam learning rate")->capture_default_str();
  app.add_option("--critic-lr", c.td3.critic_lr, "Critic Adam learning rate")->capture_default_str();
  app.add_option("--gamma", c.td3.gamma, "Discount")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--tau", c.td3.tau, "Polyak rate of the target networks")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--policy-noise", c.td3.policy_noise, "Target smoothing noise std (x half-range)")
      ->capture_default_str();
  app.add_option("--noise-clip", c.td3.noise_clip, "Target smoothing noise clip (x half-range)")->capture_default_str();
  app.add_option("--actor-critics", c.td3.actor_critics,
                 "TD3: the actor ascends the mean of the first N critics; 0: all K (ES paper, Eq. 5), 1: Q1 (Fujimoto)")
      ->capture_default_str();
  app.add_option("--bc-alpha", c.td3.bc_alpha,
                 "TD3+BC's alpha: the actor's Q term weighs alpha / mean|Q| against behaviour cloning; "
                 "-1: td3bc and sacbc 2.5, others 0")->capture_default_str();
  app.add_option("--cql-weight", c.td3.cql.weight,
                 "Offline: CQL(H)'s conservative penalty on every critic, this times (logsumexp over proposals - Q on "
                 "the data); -1: cql 5, others 0")->capture_default_str();
  app.add_option("--cql-samples", c.td3.cql.samples,
                 "Proposals of each kind per state for the penalty (uniform, policy at s, policy at s')")
      ->capture_default_str();
  app.add_option("--mcq-lambda", c.sac.mcq.lambda,
                 "MCQ's lambda: the critics' data regression weighs lambda, the policy's actions' regression to the "
                 "behaviour's best value 1 - lambda; -1: mcq 0.7, others 1 (none)")->capture_default_str();
  app.add_option("--mcq-samples", c.sac.mcq.samples, "MCQ: policy and behaviour actions per state")
      ->capture_default_str();
  app.add_option("--vae-hidden", c.sac.vae.hidden, "MCQ: hidden widths of the behaviour model's encoder and decoder")
      ->capture_default_str()->delimiter(',');
  app.add_option("--policy-delay", c.td3.policy_delay, "Critic updates per actor update; 0: td3 2, sac 1, redq 20")
      ->capture_default_str();
  app.add_option("--target-subset", c.sac.target_subset,
                 "sac/redq: critics in the target minimum, 0 = all; -1: sac 0, redq 2")->capture_default_str();
  app.add_option("--initial-alpha", c.sac.initial_alpha, "sac/redq: initial entropy temperature")
      ->capture_default_str();
  app.add_flag("!--fixed-alpha", c.sac.auto_alpha, "sac/redq: keep the temperature at --initial-alpha");
  app.add_option("--alpha-lr", c.sac.alpha_lr, "sac/redq: temperature Adam learning rate")->capture_default_str();
  app.add_option("--target-entropy", c.sac.target_entropy,
                 "sac/redq: target entropy; 0 = -|A| (redq: MBPO's per-task values)")->capture_default_str();
}

namespace {

// Where the algorithms differ in their defaults; everything else is shared.
struct AlgoDefaults {
  int critics, policy_delay, updates_per_step;
  int64_t start_steps;
  int target_subset;
  float es_alpha;
  float bc_alpha = 0.0f;
  float cql_weight = 0.0f;
  float mcq_lambda = 1.0f;
  std::vector<int> hidden = {256, 256};
  bool actor_on_min = false;
  TanhGaussianLimits head = {};
};

AlgoDefaults algo_defaults(const std::string& algo) {
  if (algo == "td3") return {.critics = 2, .policy_delay = 2, .updates_per_step = 1, .start_steps = 25000,
                             .target_subset = 0, .es_alpha = 0.2f};
  if (algo == "sac") return {.critics = 2, .policy_delay = 1, .updates_per_step = 1, .start_steps = 10000,
                             .target_subset = 0, .es_alpha = 0.2f};
  if (algo == "redq") return {.critics = 10, .policy_delay = 20, .updates_per_step = 20, .start_steps = 5000,
                              .target_subset = 2, .es_alpha = 0.0f};
  if (algo == "td3bc") return {.critics = 2, .policy_delay = 2, .updates_per_step = 1, .start_steps = 0,
                               .target_subset = 0, .es_alpha = 0.2f, .bc_alpha = 2.5f};
  if (algo == "sacbc") return {.critics = 2, .policy_delay = 1, .updates_per_step = 1, .start_steps = 0,
                               .target_subset = 0, .es_alpha = 0.2f, .bc_alpha = 2.5f};
  // CQL(TD3+BC): TD3+BC whose critics carry CQL's penalty (weight 5, CQL's Gym setting) in place of ES's.
  if (algo == "cql") return {.critics = 2, .policy_delay = 2, .updates_per_step = 1, .start_steps = 0,
                             .target_subset = 0, .es_alpha = 0.0f, .bc_alpha = 2.5f, .cql_weight = 5.0f};
  // MCQ as its authors' code runs it: SAC with 400-400-400 networks, λ 0.7, the actor on the critics' minimum, its
  // head's clamps, no ES, no cloning.
  if (algo == "mcq") return {.critics = 2, .policy_delay = 1, .updates_per_step = 1, .start_steps = 0,
                             .target_subset = 0, .es_alpha = 0.0f, .mcq_lambda = 0.7f, .hidden = {400, 400, 400},
                             .actor_on_min = true, .head = kRlkitLimits};
  throw std::invalid_argument("--algo " + algo + ": unknown algorithm (known: td3, sac, redq, td3bc, sacbc, cql, mcq)");
}

}  // namespace

void finalize(TrainConfig& c) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
  };
  require(c.steps > 0, "--steps must be positive");
  require(c.eval_every > 0, "--eval-every must be positive");
  require(c.eval_episodes > 0, "--eval-episodes must be positive");
  require(c.batch_size > 0, "--batch-size must be positive");
  require(c.buffer_size >= c.batch_size, "--buffer-size must hold at least one batch");
  require(c.log_every > 0, "--log-every must be positive");
  require(c.checkpoint_every >= 0, "--checkpoint-every must be non-negative");
  // Written so that NaN fails each test: every comparison with it is false.
  require(std::isfinite(c.exploration.noise_std) && c.exploration.noise_std >= 0,
          "--expl-noise must be a finite number >= 0");
  require(std::isfinite(c.td3.actor_lr) && c.td3.actor_lr > 0, "--actor-lr must be a finite number > 0");
  require(std::isfinite(c.td3.critic_lr) && c.td3.critic_lr > 0, "--critic-lr must be a finite number > 0");
  require(c.td3.gamma >= 0 && c.td3.gamma <= 1, "--gamma must be in [0, 1]");
  require(c.td3.tau >= 0 && c.td3.tau <= 1, "--tau must be in [0, 1]");
  require(std::isfinite(c.td3.policy_noise) && c.td3.policy_noise >= 0, "--policy-noise must be a finite number >= 0");
  require(std::isfinite(c.td3.noise_clip) && c.td3.noise_clip >= 0, "--noise-clip must be a finite number >= 0");
  require(std::isfinite(c.sac.alpha_lr) && c.sac.alpha_lr > 0, "--alpha-lr must be a finite number > 0");
  require(std::isfinite(c.sac.target_entropy), "--target-entropy must be finite");
  const AlgoDefaults d = algo_defaults(c.algo);
  if (c.td3.critics == 0) c.td3.critics = d.critics;
  if (c.td3.policy_delay == 0) c.td3.policy_delay = d.policy_delay;
  if (c.updates_per_step == 0) c.updates_per_step = d.updates_per_step;
  if (c.exploration.start_steps == -1) c.exploration.start_steps = d.start_steps;
  if (c.sac.target_subset == -1) c.sac.target_subset = d.target_subset;
  if (c.td3.es.alpha == -1.0f) c.td3.es.alpha = d.es_alpha;
  if (c.td3.bc_alpha == -1.0f) c.td3.bc_alpha = d.bc_alpha;
  require(std::isfinite(c.td3.bc_alpha) && c.td3.bc_alpha >= 0, "--bc-alpha must be a finite number >= 0");
  require(c.td3.bc_alpha == 0 || c.algo != "redq", "--bc-alpha does not apply to redq");
  if (c.td3.cql.weight == -1.0f) c.td3.cql.weight = d.cql_weight;
  require(std::isfinite(c.td3.cql.weight) && c.td3.cql.weight >= 0, "--cql-weight must be a finite number >= 0");
  require(c.td3.cql.weight == 0 || learns_from_data(c.algo),
          "--cql-weight is an offline regularizer: it applies to td3bc, sacbc and cql");
  require(c.td3.cql.samples >= 1 && c.td3.cql.samples <= 100, "--cql-samples must be between 1 and 100");
  if (c.sac.mcq.lambda == -1.0f) c.sac.mcq.lambda = d.mcq_lambda;
  require(c.sac.mcq.lambda > 0 && c.sac.mcq.lambda <= 1, "--mcq-lambda must be in (0, 1]");
  const bool mcq = c.sac.mcq.lambda < 1;
  require(!mcq || c.algo == "mcq" || c.algo == "sacbc", "--mcq-lambda applies to mcq and sacbc (SAC-based, offline)");
  require(!mcq || c.td3.cql.weight == 0, "--mcq-lambda and --cql-weight are two regularizers: give one");
  require(c.sac.mcq.samples >= 1 && c.sac.mcq.samples <= 100, "--mcq-samples must be between 1 and 100");
  for (int h : c.sac.vae.hidden)
    if (h <= 0) throw std::invalid_argument("--vae-hidden: layer widths must be positive");
  if (c.td3.hidden == std::vector<int>{0}) c.td3.hidden = d.hidden;
  c.sac.actor_on_min = d.actor_on_min;
  c.sac.head = d.head;
  require(!learns_from_data(c.algo) || !c.dataset.empty(),
          "--algo " + c.algo + " learns offline: give it --dataset FILE");
  require(c.exploration.start_steps >= 0, "--start-steps must be non-negative");
  require(c.updates_per_step > 0, "--utd must be positive");
  require(c.td3.critics >= 2 && c.td3.critics <= 64, "--critics must be between 2 and 64");
  require(std::isfinite(c.td3.es.alpha) && c.td3.es.alpha >= 0, "--es-alpha must be a finite number >= 0");
  require(c.td3.policy_delay > 0, "--policy-delay must be positive");
  require(c.td3.actor_critics >= 0 && c.td3.actor_critics <= c.td3.critics,
          "--actor-critics must be between 0 (all) and --critics");
  require(c.td3.threads >= 1, "--threads must be at least 1");
  require(c.sac.target_subset == 0 || (c.sac.target_subset >= 2 && c.sac.target_subset <= c.td3.critics),
          "--target-subset must be 0 (all) or between 2 and --critics");
  require(std::isfinite(c.sac.initial_alpha) && c.sac.initial_alpha > 0, "--initial-alpha must be a finite number > 0");
  // A resumed run lives where it was found, even if its config.toml names the directory it was first given.
  if (!c.resume.empty()) c.run_dir = c.resume;
  if (c.run_dir.empty()) c.run_dir = "runs/" + c.env + "-" + c.algo + "-s" + std::to_string(c.seed);
  for (int h : c.td3.hidden)
    if (h <= 0) throw std::invalid_argument("--hidden: layer widths must be positive");
  c.td3.es.std_mode = c.es_std == "batch-mean" ? EsStdMode::kBatchMean : EsStdMode::kPerSample;
  c.td3.es.sample_std = !c.es_population_std;
}

bool learns_from_data(const std::string& algo) { return normalizes_states(algo) || algo == "mcq"; }
bool normalizes_states(const std::string& algo) { return algo == "td3bc" || algo == "sacbc" || algo == "cql"; }

env::EnvOptions env_options(const TrainConfig& c) {
  return {.model_dir = c.model_dir, .contact_forces = c.contact_forces};
}

}  // namespace es
