#include "learner/train_metrics.h"

#include <cmath>

namespace es {

TrainMetrics::TrainMetrics(const std::string& train_csv, const std::string& eval_csv, bool resume,
                           double wall_offset_s)
    : train_(train_csv,
             {"env_steps", "updates", "wall_s", "critic_loss", "actor_loss", "q_mean", "ensemble_std",
              "updates_per_s", "env_steps_per_s", "update_ms"},
             resume),
      eval_(eval_csv, {"env_steps", "updates", "wall_s", "return_mean", "return_std", "length_mean"}, resume),
      start_(std::chrono::steady_clock::now()),
      wall_offset_s_(wall_offset_s),
      window_start_s_(wall_offset_s) {}

double TrainMetrics::wall_s() const {
  return wall_offset_s_ + std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void TrainMetrics::add_update(const UpdateStats& s, double update_s, int64_t env_steps, int64_t updates, int64_t log_every) {
  if (window_start_steps_ < 0) window_start_steps_ = env_steps - 1;
  ++n_;
  update_s_ += update_s;
  critic_loss_ += s.critic_loss;
  q_mean_ += s.q_mean;
  ensemble_std_ += s.ensemble_std;
  if (!std::isnan(s.actor_loss)) {
    actor_loss_ += s.actor_loss;
    ++actor_n_;
  }
  if (n_ < log_every) return;
  const double now = wall_s();
  const double dt = std::max(now - window_start_s_, 1e-9);
  train_.row({static_cast<double>(env_steps), static_cast<double>(updates), now, critic_loss_ / n_,
              actor_n_ ? actor_loss_ / actor_n_ : std::nan(""), q_mean_ / n_, ensemble_std_ / n_, n_ / dt,
              static_cast<double>(env_steps - window_start_steps_) / dt, 1e3 * update_s_ / n_});
  n_ = actor_n_ = 0;
  critic_loss_ = actor_loss_ = q_mean_ = ensemble_std_ = update_s_ = 0;
  window_start_s_ = now;
  window_start_steps_ = env_steps;
}

void TrainMetrics::add_eval(const EvalResult& r, int64_t env_steps, int64_t updates) {
  eval_.row({static_cast<double>(env_steps), static_cast<double>(updates), wall_s(), r.return_mean, r.return_std,
             r.length_mean});
}

}  // namespace es
