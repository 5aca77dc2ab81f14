#include "learner/td3.h"

#include <algorithm>

#include "common/policy.h"
#include "learner/behavior_cloning.h"

namespace es {

Td3::Td3(int obs_dim, ActionBox box, Td3Config config, uint64_t seed)
    : box_(std::move(box)),
      config_(std::move(config)),
      rng_(seed),
      pool_(config_.threads),
      actor_(deterministic_policy_spec(obs_dim, box_.dim(), config_.hidden)),
      actor_target_(actor_.spec()),
      actor_opt_(actor_.num_params(), {.lr = config_.actor_lr}),
      critics_(obs_dim, box_.dim(), config_.critics, config_.hidden, config_.critic_lr, rng_, &pool_) {
  if (config_.policy_delay < 1) throw std::invalid_argument("td3: policy delay must be at least 1");
  if (config_.cql.weight > 0.0f && !(config_.policy_noise > 0.0f && config_.cql.samples > 0))
    throw std::invalid_argument("td3: the conservative penalty needs --policy-noise > 0 and --cql-samples > 0");
  proposal_sigma_ = box_.half_range * config_.policy_noise;
  proposals_.weight = config_.cql.weight;
  actor_.init_default(rng_);
  actor_target_.params() = actor_.params();
  actor_.set_thread_pool(&pool_);
  actor_target_.set_thread_pool(&pool_);
}

void Td3::to_box(const Matrix& pre, Matrix* action) const {
  *action = (pre.array().colwise() * box_.half_range.array()).colwise() + box_.mid.array();
}

void Td3::propose(const TransitionBatch& batch) {
  const int n = config_.cql.samples;
  const Eigen::Index b = batch.size();
  start_proposals(box_, rng_, batch.obs, n, &proposals_);
  to_box(actor_.forward(batch.obs), &action_);
  gaussian_proposals(action_, proposal_sigma_, box_, rng_, n, n * b, &proposals_);
  to_box(actor_.forward(batch.next_obs), &action_);
  gaussian_proposals(action_, proposal_sigma_, box_, rng_, n, 2 * n * b, &proposals_);
}

UpdateStats Td3::update(const TransitionBatch& batch) {
  UpdateStats stats;
  // Critics: target action π'(s') + clipped Gaussian smoothing noise, clipped to the box.
  to_box(actor_target_.forward(batch.next_obs), &action_);
  for (Eigen::Index j = 0; j < action_.cols(); ++j)
    for (int i = 0; i < box_.dim(); ++i) {
      const float scale = box_.half_range[i];
      const float noise = std::clamp(static_cast<float>(rng_.normal()) * config_.policy_noise * scale,
                                     -config_.noise_clip * scale, config_.noise_clip * scale);
      action_(i, j) = std::clamp(action_(i, j) + noise, box_.low[i], box_.high[i]);
    }
  stats.ensemble_std = critics_.next_value(batch.next_obs, action_, config_.es, {}, true, &next_value_);
  target_.resize(1, batch.size());
  bootstrap_target(batch.reward, batch.terminated, next_value_, config_.gamma, target_);
  const bool conservative = config_.cql.weight > 0.0f;
  if (conservative) propose(batch);
  stats.critic_loss =
      critics_.regress(batch.obs, batch.action, target_, &stats.q_mean, conservative ? &proposals_ : nullptr);

  // Delayed actor: ascend mean_k Q_k(s, π(s)), then move every target network.
  if (++updates_ % config_.policy_delay != 0) return stats;
  to_box(actor_.forward(batch.obs), &action_);
  const bool bc = config_.bc_alpha > 0.0f;
  float mean_abs_q = 0.0f;
  const float q = critics_.mean_q_action_gradient(batch.obs, action_, &grad_action_, config_.actor_critics,
                                                  bc ? &mean_abs_q : nullptr);
  const float lambda = bc_lambda(config_.bc_alpha, mean_abs_q);
  stats.actor_loss = -lambda * q;
  // dL/d(tanh output) = −λ(dQ/da ⊙ half_range) / B for L = −λ·mean_j Q(s_j, π(s_j)).
  // (The factor goes through a member: Eigen would evaluate the expression into a heap temporary.)
  const auto n = static_cast<float>(batch.size());
  grad_scale_ = box_.half_range * (-lambda / n);
  grad_action_.array().colwise() *= grad_scale_.array();
  if (bc) stats.actor_loss += add_bc_gradient(action_, batch.action, &box_.half_range, &bc_diff_, &grad_action_);
  actor_.backward_params(grad_action_);
  actor_opt_.step(actor_.params(), actor_.grads(), &pool_);
  nn::polyak_update(actor_target_.params(), actor_.params(), config_.tau, &pool_);
  critics_.update_targets(config_.tau);
  return stats;
}

void Td3::save(BinaryWriter& w) const {
  w.pod<int64_t>(updates_);
  rng_.save(w);
  save_params(w, actor_);
  save_params(w, actor_target_);
  actor_opt_.save(w.stream());
  critics_.save(w);
}

void Td3::load(BinaryReader& r) {
  updates_ = r.pod<int64_t>("td3 updates");
  rng_.load(r);
  load_params(r, actor_, "actor");
  load_params(r, actor_target_, "actor target");
  actor_opt_.load(r.stream());
  critics_.load(r);
}

}  // namespace es
