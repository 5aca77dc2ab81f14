#include "learner/train_metrics.h"

#include <algorithm>
#include <cmath>

#include "learner/divergence.h"

namespace es {

namespace {

std::vector<std::string> eval_columns(bool d4rl) {
  std::vector<std::string> c{"env_steps", "updates", "wall_s", "return_mean", "return_std", "length_mean"};
  if (d4rl) c.push_back("normalized_score");
  return c;
}

}  // namespace

TrainMetrics::TrainMetrics(const std::string& train_csv, const std::string& eval_csv,
                           std::optional<CsvResume> resume, double wall_offset_s, const TrainWindow& window,
                           std::optional<dataset::ReferenceScores> d4rl)
    : train_(train_csv,
             {"env_steps", "updates", "wall_s", "critic_loss", "actor_loss", "q_mean", "ensemble_std",
              "updates_per_s", "env_steps_per_s", "update_ms"},
             resume),
      eval_(eval_csv, eval_columns(d4rl.has_value()), resume),
      start_(std::chrono::steady_clock::now()),
      wall_offset_s_(wall_offset_s),
      window_(window),
      window_start_s_(wall_offset_s),
      d4rl_(d4rl) {}

double TrainMetrics::wall_s() const {
  return wall_offset_s_ + std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void TrainMetrics::add_update(const UpdateStats& s, double update_s, int64_t env_steps, int64_t updates,
                              int64_t log_every) {
  TrainWindow& w = window_;
  if (w.start_env_steps < 0) w.start_env_steps = std::max<int64_t>(env_steps - 1, 0);  // offline: env_steps stays 0
  ++w.updates;
  w.update_s += update_s;
  w.critic_loss += s.critic_loss;
  w.q_mean += s.q_mean;
  if (!std::isnan(s.ensemble_std)) {
    w.ensemble_std += s.ensemble_std;
    ++w.disagreement_updates;
  }
  if (!std::isnan(s.actor_loss)) {
    w.actor_loss += s.actor_loss;
    ++w.actor_updates;
  }
  if (w.updates < log_every) return;
  const double now = wall_s();
  const double dt = std::max(now - window_start_s_, 1e-9);
  const auto n = static_cast<double>(w.updates);
  const auto mean = [](double sum, int64_t count) { return count ? sum / static_cast<double>(count) : std::nan(""); };
  train_.row({static_cast<double>(env_steps), static_cast<double>(updates), now, w.critic_loss / n,
              mean(w.actor_loss, w.actor_updates), w.q_mean / n, mean(w.ensemble_std, w.disagreement_updates), n / dt,
              static_cast<double>(env_steps - w.start_env_steps) / dt, 1e3 * w.update_s / n});
  w = TrainWindow{.start_env_steps = env_steps};
  window_start_s_ = now;
}

void TrainMetrics::timed_update(Agent& agent, const TransitionBatch& batch, int64_t env_steps, int64_t log_every) {
  const auto t0 = std::chrono::steady_clock::now();
  const UpdateStats stats = agent.update(batch);
  const double update_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  check_update_finite(stats, agent.updates());
  add_update(stats, update_s, env_steps, agent.updates(), log_every);
}

void TrainMetrics::add_eval(const EvalResult& r, int64_t env_steps, int64_t updates) {
  const double row[] = {static_cast<double>(env_steps), static_cast<double>(updates), wall_s(), r.return_mean,
                        r.return_std, r.length_mean, d4rl_ ? normalized_score(*d4rl_, r.return_mean) : 0.0};
  eval_.row(std::span(row, d4rl_ ? 7 : 6));
}

void TrainWindow::save(BinaryWriter& w) const {
  for (const int64_t v : {updates, actor_updates, start_env_steps, disagreement_updates}) w.pod<int64_t>(v);
  for (const double v : {critic_loss, actor_loss, q_mean, ensemble_std, update_s}) w.pod<double>(v);
}

void TrainWindow::load(BinaryReader& r, bool counts_disagreement) {
  for (int64_t* v : {&updates, &actor_updates, &start_env_steps}) *v = r.pod<int64_t>("train.csv window");
  disagreement_updates = counts_disagreement ? r.pod<int64_t>("train.csv window") : updates;
  for (double* v : {&critic_loss, &actor_loss, &q_mean, &ensemble_std, &update_s})
    *v = r.pod<double>("train.csv window");
}

}  // namespace es
