#include "learner/train_config.h"

#include <stdexcept>

namespace es {

void add_train_flags(CLI::App& app, TrainConfig& c) {
  app.set_config("--config", "", "Read flags from a TOML file (e.g. a run's config.toml); command-line flags win");
  app.add_option("--env", c.env, "Environment id (Hopper-v2, ...)")->capture_default_str();
  app.add_option("--algo", c.algo, "Algorithm: td3")->capture_default_str();
  app.add_option("--model-dir", c.model_dir, "Directory of MJCF models (default: $ES_MODEL_DIR or built-in)");
  app.add_flag("--contact-forces", c.contact_forces, "Compute cfrc_ext (MuJoCo-1.50-era v2); off = mujoco-py 2.x");
  app.add_option("--steps", c.steps, "Total env steps")->capture_default_str();
  app.add_option("--start-steps", c.exploration.start_steps, "Uniform random actions (and no updates) for this many steps")
      ->capture_default_str();
  app.add_option("--seed", c.seed, "Seed of every random stream in the run")->capture_default_str();
  app.add_option("--eval-every", c.eval_every, "Env steps between evaluations")->capture_default_str();
  app.add_option("--eval-episodes", c.eval_episodes, "Deterministic episodes per evaluation")->capture_default_str();
  app.add_option("--run-dir", c.run_dir, "Run directory (default runs/<env>-<algo>-s<seed>)");
  app.add_option("--resume", c.resume, "Continue the run in this directory from its checkpoint");
  app.add_option("--batch-size", c.batch_size, "Minibatch size")->capture_default_str();
  app.add_option("--buffer-size", c.buffer_size, "Replay capacity (transitions)")->capture_default_str();
  app.add_option("--log-every", c.log_every, "Updates per train.csv row")->capture_default_str();
  app.add_option("--checkpoint-every", c.checkpoint_every, "Env steps between checkpoints (0: only at the end)")
      ->capture_default_str();
  app.add_option("--expl-noise", c.exploration.noise_std, "Exploration noise std (x action half-range)")->capture_default_str();
  app.add_option("--critics", c.td3.critics, "Critics in the ensemble (K >= 2)")->capture_default_str()->check(CLI::Range(2, 64));
  app.add_option("--es-alpha", c.td3.es.alpha, "ES penalty weight alpha (0: plain min-of-K target)")->capture_default_str();
  app.add_option("--es-std", c.es_std, "per-sample (paper Eq. 3) or batch-mean (authors' code)")->capture_default_str()
      ->check(CLI::IsMember({"per-sample", "batch-mean"}));
  app.add_flag("--es-population-std", c.es_population_std, "Divide the ensemble variance by K instead of K-1");
  app.add_option("--hidden", c.td3.hidden, "Hidden layer widths of actor and critics")->capture_default_str()->delimiter(',');
  app.add_option("--actor-lr", c.td3.actor_lr, "Actor Adam learning rate")->capture_default_str();
  app.add_option("--critic-lr", c.td3.critic_lr, "Critic Adam learning rate")->capture_default_str();
  app.add_option("--gamma", c.td3.gamma, "Discount")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--tau", c.td3.tau, "Polyak rate of the target networks")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app.add_option("--policy-noise", c.td3.policy_noise, "Target smoothing noise std (x half-range)")->capture_default_str();
  app.add_option("--noise-clip", c.td3.noise_clip, "Target smoothing noise clip (x half-range)")->capture_default_str();
  app.add_option("--policy-delay", c.td3.policy_delay, "Critic updates per actor update")->capture_default_str();
}

void finalize(TrainConfig& c) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
  };
  require(c.steps > 0, "--steps must be positive");
  require(c.exploration.start_steps >= 0, "--start-steps must be non-negative");
  require(c.eval_every > 0, "--eval-every must be positive");
  require(c.eval_episodes > 0, "--eval-episodes must be positive");
  require(c.batch_size > 0, "--batch-size must be positive");
  require(c.buffer_size >= c.batch_size, "--buffer-size must hold at least one batch");
  require(c.log_every > 0, "--log-every must be positive");
  require(c.checkpoint_every >= 0, "--checkpoint-every must be non-negative");
  require(c.exploration.noise_std >= 0, "--expl-noise must be non-negative");
  require(c.td3.es.alpha >= 0, "--es-alpha must be non-negative");
  require(c.td3.policy_delay > 0, "--policy-delay must be positive");
  if (c.algo != "td3") throw std::invalid_argument("--algo " + c.algo + ": unknown algorithm (known: td3)");
  // A resumed run lives where it was found, even if its config.toml names the directory it was first given.
  if (!c.resume.empty()) c.run_dir = c.resume;
  if (c.run_dir.empty()) c.run_dir = "runs/" + c.env + "-" + c.algo + "-s" + std::to_string(c.seed);
  for (int h : c.td3.hidden)
    if (h <= 0) throw std::invalid_argument("--hidden: layer widths must be positive");
  c.td3.es.std_mode = c.es_std == "batch-mean" ? EsStdMode::kBatchMean : EsStdMode::kPerSample;
  c.td3.es.sample_std = !c.es_population_std;
}

env::EnvOptions env_options(const TrainConfig& c) {
  return {.model_dir = c.model_dir, .contact_forces = c.contact_forces};
}

}  // namespace es
