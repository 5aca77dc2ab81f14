#include "learner/td3.h"

#include <algorithm>
#include <stdexcept>

#include "common/nn/loss.h"
#include "common/policy.h"

namespace es {
namespace {

nn::MlpSpec critic_spec(int obs_dim, int act_dim, const std::vector<int>& hidden) {
  return {.input_dim = obs_dim + act_dim, .hidden = hidden, .output_dim = 1};
}

}  // namespace

Td3::Td3(int obs_dim, ActionBox box, Td3Config config, uint64_t seed)
    : obs_dim_(obs_dim),
      box_(std::move(box)),
      config_(std::move(config)),
      rng_(seed),
      actor_(deterministic_policy_spec(obs_dim, box_.dim(), config_.hidden)),
      actor_target_(actor_.spec()),
      actor_opt_(actor_.num_params(), {.lr = config_.actor_lr}) {
  if (config_.critics < 2) throw std::invalid_argument("td3: --critics must be at least 2");
  if (config_.policy_delay < 1) throw std::invalid_argument("td3: policy delay must be at least 1");
  actor_.init_default(rng_);
  actor_target_.params() = actor_.params();
  for (int k = 0; k < config_.critics; ++k) {
    critics_.emplace_back(critic_spec(obs_dim, box_.dim(), config_.hidden));
    critics_.back().init_default(rng_);
    critic_targets_.push_back(critics_.back());
    critic_opts_.emplace_back(critics_.back().num_params(), nn::AdamConfig{.lr = config_.critic_lr});
  }
}

void Td3::resize_workspace(Eigen::Index batch) {
  if (state_action_.cols() == batch) return;
  state_action_.resize(obs_dim_ + box_.dim(), batch);
  q_next_.resize(config_.critics, batch);
  next_value_.resize(1, batch);
  target_.resize(1, batch);
  grad_q_.resize(1, batch);
  grad_action_.resize(box_.dim(), batch);
}

UpdateStats Td3::update(const TransitionBatch& batch) {
  resize_workspace(batch.size());
  UpdateStats stats;
  stats.critic_loss = update_critics(batch, &stats);
  ++updates_;
  if (updates_ % config_.policy_delay == 0) {
    stats.actor_loss = update_actor(batch);
    nn::polyak_update(actor_target_.params(), actor_.params(), config_.tau);
    for (int k = 0; k < config_.critics; ++k)
      nn::polyak_update(critic_targets_[k].params(), critics_[k].params(), config_.tau);
  }
  return stats;
}

float Td3::update_critics(const TransitionBatch& batch, UpdateStats* stats) {
  const Eigen::Index b = batch.size();
  const int act_dim = box_.dim();
  auto states = state_action_.topRows(obs_dim_);
  auto actions = state_action_.bottomRows(act_dim);

  // Target action: π'(s') plus clipped Gaussian smoothing noise, clipped to the box.
  states = batch.next_obs;
  const Matrix& target_pre = actor_target_.forward(batch.next_obs);
  for (Eigen::Index j = 0; j < b; ++j)
    for (int i = 0; i < act_dim; ++i) {
      const float scale = box_.half_range[i];
      const float noise = std::clamp(static_cast<float>(rng_.normal()) * config_.policy_noise * scale,
                                     -config_.noise_clip * scale, config_.noise_clip * scale);
      actions(i, j) = std::clamp(box_.mid[i] + scale * target_pre(i, j) + noise, box_.low[i], box_.high[i]);
    }
  for (int k = 0; k < config_.critics; ++k) q_next_.row(k) = critic_targets_[k].forward(state_action_);
  stats->ensemble_std = penalized_next_value(q_next_, config_.es, next_value_);
  bootstrap_target(batch.reward, batch.terminated, next_value_, config_.gamma, target_);

  states = batch.obs;
  actions = batch.action;
  float loss = 0.0f;
  double q_sum = 0.0;
  for (int k = 0; k < config_.critics; ++k) {
    const Matrix& q = critics_[k].forward(state_action_);
    q_sum += q.sum();
    loss += nn::mse_loss(q, target_, grad_q_);
    critics_[k].backward(grad_q_);
    critic_opts_[k].step(critics_[k].params(), critics_[k].grads());
  }
  stats->q_mean = static_cast<float>(q_sum / static_cast<double>(config_.critics * b));
  return loss;
}

float Td3::update_actor(const TransitionBatch& batch) {
  const Eigen::Index b = batch.size();
  const int act_dim = box_.dim();
  auto actions = state_action_.bottomRows(act_dim);
  state_action_.topRows(obs_dim_) = batch.obs;
  const Matrix& pre = actor_.forward(batch.obs);
  actions = (pre.array().colwise() * box_.half_range.array()).colwise() + box_.mid.array();

  // Loss −mean_j mean_k Q_k(s_j, π(s_j)); dL/dQ_k = −1/(K·B). Only the critics' input gradient is needed.
  grad_q_.setConstant(-1.0f / static_cast<float>(config_.critics * b));
  grad_action_.setZero();
  double q_sum = 0.0;
  for (int k = 0; k < config_.critics; ++k) {
    q_sum += critics_[k].forward(state_action_).sum();
    grad_action_ += critics_[k].backward(grad_q_, /*want_param_grads=*/false).bottomRows(act_dim);
  }
  grad_action_.array().colwise() *= box_.half_range.array();
  actor_.backward(grad_action_);
  actor_opt_.step(actor_.params(), actor_.grads());
  return static_cast<float>(-q_sum / static_cast<double>(config_.critics * b));
}

void Td3::save(BinaryWriter& w) const {
  w.pod<int64_t>(updates_);
  rng_.save(w);
  auto save_net = [&](const nn::Mlp& net) {
    w.pod<int64_t>(net.num_params());
    w.bytes(net.params().data(), sizeof(float) * static_cast<size_t>(net.num_params()));
  };
  save_net(actor_);
  save_net(actor_target_);
  actor_opt_.save(w.stream());
  w.pod<int32_t>(config_.critics);
  for (int k = 0; k < config_.critics; ++k) {
    save_net(critics_[k]);
    save_net(critic_targets_[k]);
    critic_opts_[k].save(w.stream());
  }
}

void Td3::load(BinaryReader& r) {
  updates_ = r.pod<int64_t>("td3 updates");
  rng_.load(r);
  auto load_net = [&](nn::Mlp& net, const char* what) {
    const auto n = r.pod<int64_t>(what);
    if (n != net.num_params())
      r.fail(std::string(what) + " has " + std::to_string(n) + " parameters, this agent's has " +
             std::to_string(net.num_params()) + " (different env or --hidden?)");
    r.bytes(net.params().data(), sizeof(float) * static_cast<size_t>(n), what);
  };
  load_net(actor_, "actor");
  load_net(actor_target_, "actor target");
  actor_opt_.load(r.stream());
  const auto k = r.pod<int32_t>("critic count");
  if (k != config_.critics)
    r.fail("checkpoint has " + std::to_string(k) + " critics, --critics is " + std::to_string(config_.critics));
  for (int i = 0; i < k; ++i) {
    load_net(critics_[i], "critic");
    load_net(critic_targets_[i], "critic target");
    critic_opts_[i].load(r.stream());
  }
}

}  // namespace es
