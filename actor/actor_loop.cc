#include "actor/actor_loop.h"

#include <algorithm>

namespace es {

ActorLoop::ActorLoop(std::unique_ptr<env::Env> env, Policy policy, ExplorationConfig exploration, uint64_t seed,
                     int batch_size)
    : env_(std::move(env)),
      policy_(std::move(policy)),
      exploration_(exploration),
      rng_(seed),
      batch_size_(batch_size),
      obs_(env_->spec().obs_dim),
      next_obs_(env_->spec().obs_dim),
      action_(env_->spec().act_dim) {
  pending_.resize(env_->spec().obs_dim, env_->spec().act_dim, batch_size_);
  begin_episode();
}

void ActorLoop::begin_episode() {
  env_->reset(rng_, obs_);
  episode_return_ = 0.0;
  episode_length_ = 0;
}

bool ActorLoop::sync(PolicySource& source) {
  const auto version = source.latest(policy_version_, &params_);
  if (!version) return false;
  policy_.set_params(params_);
  policy_version_ = *version;
  return true;
}

void ActorLoop::choose_action() {
  const ActionBox& box = policy_.box();
  if (steps_ < exploration_.start_steps || policy_version_ == 0) {
    for (int i = 0; i < box.dim(); ++i) action_[i] = rng_.uniform(box.low[i], box.high[i]);
    return;
  }
  if (policy_.head() == PolicyHead::kTanhGaussian) {
    policy_.sample(obs_, rng_, action_);  // a stochastic policy explores by itself
    return;
  }
  policy_.act(obs_, action_);
  for (int i = 0; i < box.dim(); ++i) {
    const double noisy = action_[i] + rng_.normal() * exploration_.noise_std * box.half_range[i];
    action_[i] = std::clamp(noisy, static_cast<double>(box.low[i]), static_cast<double>(box.high[i]));
  }
}

std::optional<EpisodeEnd> ActorLoop::step(TransitionSink& sink) {
  choose_action();
  const env::StepResult result = env_->step(action_, next_obs_);
  ++steps_;
  ++episode_length_;
  episode_return_ += result.reward;

  const Eigen::Index c = pending_count_++;
  for (size_t i = 0; i < obs_.size(); ++i) {
    pending_.obs(i, c) = static_cast<float>(obs_[i]);
    pending_.next_obs(i, c) = static_cast<float>(next_obs_[i]);
  }
  for (size_t i = 0; i < action_.size(); ++i) pending_.action(i, c) = static_cast<float>(action_[i]);
  pending_.reward(c) = static_cast<float>(result.reward);
  pending_.terminated(c) = result.terminated ? 1.0f : 0.0f;
  pending_.truncated(c) = result.truncated ? 1.0f : 0.0f;
  if (pending_count_ == batch_size_) flush(sink);

  if (!result.terminated && !result.truncated) {
    std::swap(obs_, next_obs_);
    return std::nullopt;
  }
  const EpisodeEnd end{episode_return_, episode_length_, result.terminated};
  begin_episode();
  return end;
}

void ActorLoop::flush(TransitionSink& sink) {
  if (pending_count_ == 0) return;
  if (pending_count_ == batch_size_) {
    sink.add(pending_);
  } else {
    TransitionBatch partial;  // rare (shutdown only), so the copy is fine
    partial.resize(pending_.obs_dim(), pending_.act_dim(), pending_count_);
    partial.obs = pending_.obs.leftCols(pending_count_);
    partial.action = pending_.action.leftCols(pending_count_);
    partial.reward = pending_.reward.leftCols(pending_count_);
    partial.next_obs = pending_.next_obs.leftCols(pending_count_);
    partial.terminated = pending_.terminated.leftCols(pending_count_);
    partial.truncated = pending_.truncated.leftCols(pending_count_);
    sink.add(partial);
  }
  pending_count_ = 0;
}

void ActorLoop::save(BinaryWriter& w) const {
  w.pod<int64_t>(steps_);
  rng_.save(w);
}

void ActorLoop::load(BinaryReader& r) {
  steps_ = r.pod<int64_t>("actor steps");
  rng_.load(r);
  pending_count_ = 0;
  begin_episode();
}

}  // namespace es
