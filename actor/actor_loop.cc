#include "actor/actor_loop.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace es {

namespace {

std::vector<std::unique_ptr<env::Env>> one(std::unique_ptr<env::Env> env) {
  std::vector<std::unique_ptr<env::Env>> envs;
  envs.push_back(std::move(env));
  return envs;
}

}  // namespace

ActorLoop::ActorLoop(std::unique_ptr<env::Env> env, Policy policy, ExplorationConfig exploration, uint64_t seed,
                     int batch_size)
    : ActorLoop(one(std::move(env)), std::move(policy), exploration, seed, batch_size) {}

ActorLoop::ActorLoop(std::vector<std::unique_ptr<env::Env>> envs, Policy policy, ExplorationConfig exploration,
                     uint64_t seed, int batch_size)
    : obs_dim_(envs.empty() || !envs.front() ? 0 : envs.front()->spec().obs_dim),
      act_dim_(envs.empty() || !envs.front() ? 0 : envs.front()->spec().act_dim),
      policy_(std::move(policy)),
      exploration_(exploration),
      rng_(seed),
      batch_size_(batch_size) {
  if (envs.empty()) throw std::invalid_argument("actor: needs at least one env");
  for (const auto& env : envs) {
    if (!env || env->spec().id != envs.front()->spec().id)
      throw std::invalid_argument("actor: every env must be the same task");
  }
  const int n = static_cast<int>(envs.size());
  if (batch_size_ < 1 || batch_size_ % n != 0)
    throw std::invalid_argument("actor: transitions per message (" + std::to_string(batch_size_) +
                                ") must be a positive multiple of the envs (" + std::to_string(n) + ")");
  for (auto& env : envs) {
    const auto limit = static_cast<size_t>(std::max(env->spec().max_episode_steps, 1));
    slots_.push_back({.env = std::move(env), .actions = std::vector<double>(limit * static_cast<size_t>(act_dim_))});
  }
  obs_.resize(static_cast<size_t>(n * obs_dim_));
  next_obs_.resize(obs_.size());
  action_.resize(static_cast<size_t>(n * act_dim_));
  ends_.reserve(static_cast<size_t>(n));
  pending_.resize(obs_dim_, act_dim_, batch_size_);
  for (int e = 0; e < n; ++e) begin_episode(e);
}

void ActorLoop::begin_episode(int e) {
  Slot& slot = slots_[static_cast<size_t>(e)];
  slot.reset_rng = rng_;
  slot.env->reset(rng_, obs(e));
  slot.episode_return = 0.0;
  slot.episode_length = 0;
}

bool ActorLoop::sync(PolicySource& source) {
  const auto version = source.latest(policy_version_, &params_);
  if (!version) return false;
  policy_.set_params(params_);
  policy_version_ = *version;
  return true;
}

void ActorLoop::choose_actions() {
  const ActionBox& box = policy_.box();
  const int n = num_envs();
  if (steps_ < exploration_.start_steps || policy_version_ == 0) {
    for (int e = 0; e < n; ++e)
      for (int i = 0; i < box.dim(); ++i) action(e)[i] = rng_.uniform(box.low[i], box.high[i]);
    return;
  }
  if (policy_.head() == PolicyHead::kTanhGaussian) {
    policy_.sample(obs_, n, rng_, action_);  // a stochastic policy explores by itself
    return;
  }
  policy_.act(obs_, n, action_);
  for (int e = 0; e < n; ++e)
    for (int i = 0; i < box.dim(); ++i) {
      const double noisy = action(e)[i] + rng_.normal() * exploration_.noise_std * box.half_range[i];
      action(e)[i] = std::clamp(noisy, static_cast<double>(box.low[i]), static_cast<double>(box.high[i]));
    }
}

std::span<const EpisodeEnd> ActorLoop::step(TransitionSink& sink) {
  choose_actions();
  ends_.clear();
  for (int e = 0; e < num_envs(); ++e) {
    Slot& slot = slots_[static_cast<size_t>(e)];
    const auto recorded = static_cast<size_t>(slot.episode_length * act_dim_);
    if (recorded == slot.actions.size())
      throw std::logic_error("actor: " + slot.env->spec().id + " ran past its time limit of " +
                             std::to_string(slot.env->spec().max_episode_steps) + " steps");
    std::ranges::copy(action(e), slot.actions.begin() + static_cast<std::ptrdiff_t>(recorded));
    const env::StepResult result = slot.env->step(action(e), next_obs(e));
    ++steps_;
    ++slot.episode_length;
    slot.episode_return += result.reward;

    const Eigen::Index c = pending_count_++;
    for (int i = 0; i < obs_dim_; ++i) {
      pending_.obs(i, c) = static_cast<float>(obs(e)[i]);
      pending_.next_obs(i, c) = static_cast<float>(next_obs(e)[i]);
    }
    for (int i = 0; i < act_dim_; ++i) pending_.action(i, c) = static_cast<float>(action(e)[i]);
    pending_.reward(c) = static_cast<float>(result.reward);
    pending_.terminated(c) = result.terminated ? 1.0f : 0.0f;
    pending_.truncated(c) = result.truncated ? 1.0f : 0.0f;
    if (pending_count_ == batch_size_) flush(sink);

    if (!result.terminated && !result.truncated) {
      std::ranges::copy(next_obs(e), obs(e).begin());
      continue;
    }
    ends_.push_back({slot.episode_return, slot.episode_length, result.terminated});
    begin_episode(e);
  }
  return ends_;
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
  w.pod<int32_t>(num_envs());
  for (int e = 0; e < num_envs(); ++e) {
    const Slot& slot = slots_[static_cast<size_t>(e)];
    slot.reset_rng.save(w);
    w.pod<int64_t>(slot.episode_length);
    w.pod<double>(slot.episode_return);
    w.bytes(slot.actions.data(), sizeof(double) * static_cast<size_t>(slot.episode_length * act_dim_));
    w.bytes(obs_.data() + e * obs_dim_, sizeof(double) * static_cast<size_t>(obs_dim_));
  }
}

bool ActorLoop::replay_episode(int e, int64_t length, double episode_return, std::span<const double> saved_obs) {
  Slot& slot = slots_[static_cast<size_t>(e)];
  Rng replay_rng = slot.reset_rng;
  slot.env->reset(replay_rng, obs(e));
  slot.episode_return = 0.0;
  for (slot.episode_length = 0; slot.episode_length < length; ++slot.episode_length) {
    const std::span<const double> a(slot.actions.data() + slot.episode_length * act_dim_,
                                    static_cast<size_t>(act_dim_));
    const env::StepResult result = slot.env->step(a, next_obs(e));
    if (result.terminated || result.truncated) return false;
    slot.episode_return += result.reward;
    std::ranges::copy(next_obs(e), obs(e).begin());
  }
  return slot.episode_return == episode_return && std::ranges::equal(obs(e), saved_obs);
}

int ActorLoop::load(BinaryReader& r) {
  steps_ = r.pod<int64_t>("actor steps");
  rng_.load(r);
  if (const auto n = r.pod<int32_t>("actor envs"); n != num_envs())
    r.fail("the checkpoint's actor stepped " + std::to_string(n) + " envs, this one " + std::to_string(num_envs()));
  pending_count_ = 0;
  int restarted = 0;
  std::vector<double> saved_obs(static_cast<size_t>(obs_dim_));
  for (int e = 0; e < num_envs(); ++e) {
    Slot& slot = slots_[static_cast<size_t>(e)];
    slot.reset_rng.load(r);
    const auto length = r.pod<int64_t>("episode length");
    const auto episode_return = r.pod<double>("episode return");
    if (length < 0 || static_cast<size_t>(length * act_dim_) > slot.actions.size())
      r.fail("episode length " + std::to_string(length) + " is outside the env's time limit");
    r.bytes(slot.actions.data(), sizeof(double) * static_cast<size_t>(length * act_dim_), "episode actions");
    r.bytes(saved_obs.data(), sizeof(double) * saved_obs.size(), "observation");
    if (!replay_episode(e, length, episode_return, saved_obs)) {
      ++restarted;
      begin_episode(e);
    }
  }
  return restarted;
}

}  // namespace es
