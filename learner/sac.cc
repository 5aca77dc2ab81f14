#include "learner/sac.h"

#include <cmath>
#include <numeric>
#include <stdexcept>

#include "common/policy.h"
#include "learner/behavior_cloning.h"

namespace es {

Sac::Sac(int obs_dim, ActionBox box, SacConfig config, uint64_t seed)
    : box_(std::move(box)),
      config_(std::move(config)),
      rng_(seed),
      pool_(config_.threads),
      actor_(gaussian_policy_spec(obs_dim, box_.dim(), config_.hidden)),
      actor_opt_(actor_.num_params(), {.lr = config_.actor_lr}),
      critics_(obs_dim, box_.dim(), config_.critics, config_.hidden, config_.critic_lr, rng_, &pool_),
      log_alpha_(Vector::Constant(1, std::log(config_.initial_alpha))),
      grad_log_alpha_(1),
      alpha_opt_(1, {.lr = config_.alpha_lr}),
      subset_pool_(static_cast<size_t>(config_.critics)) {
  if (config_.target_subset < 0 || config_.target_subset == 1 || config_.target_subset > config_.critics)
    throw std::invalid_argument("sac: --target-subset must be 0 (all) or between 2 and --critics");
  if (config_.policy_delay < 1) throw std::invalid_argument("sac: policy delay must be at least 1");
  if (!(config_.initial_alpha > 0)) throw std::invalid_argument("sac: --initial-alpha must be positive");
  if (config_.cql.weight > 0.0f && config_.cql.samples < 1)
    throw std::invalid_argument("sac: the conservative penalty needs --cql-samples > 0");
  proposals_.weight = config_.cql.weight;
  if (!(config_.mcq.lambda > 0.0f && config_.mcq.lambda <= 1.0f) || config_.mcq.samples < 1)
    throw std::invalid_argument("sac: MCQ needs --mcq-lambda in (0, 1] and --mcq-samples > 0");
  if (config_.actor_on_min && config_.bc_alpha > 0.0f)
    throw std::invalid_argument("sac: the minimum-critic actor has no TD3+BC normalizer; it does not clone");
  if (config_.mcq.lambda < 1.0f && config_.cql.weight > 0.0f)
    throw std::invalid_argument("sac: CQL's penalty and MCQ's regression are two regularizers: give one");
  ood_.lambda = config_.mcq.lambda;
  if (config_.target_entropy == 0.0f) config_.target_entropy = -static_cast<float>(box_.dim());
  actor_.init_default(rng_);
  actor_.set_thread_pool(&pool_);
  if (config_.mcq.lambda < 1.0f) vae_.emplace(obs_dim, box_, config_.vae, rng_, &pool_);
}

void random_subset(int m, Rng& rng, std::vector<int>* pool, std::vector<int>* out) {
  out->clear();
  std::iota(pool->begin(), pool->end(), 0);
  const int n = static_cast<int>(pool->size());
  for (int i = 0; i < m; ++i) {
    const auto j = i + static_cast<int>(rng.below(static_cast<uint64_t>(n - i)));
    std::swap((*pool)[i], (*pool)[j]);
    out->push_back((*pool)[i]);
  }
}

void Sac::draw_policy_actions(const Eigen::Ref<const Matrix>& obs, int n, Eigen::Index first, Matrix* actions,
                              Matrix* log_prob) {
  // n draws per state in one pass: the head's output repeated n times, draw-major.
  const Eigen::Index b = obs.cols();
  const Matrix& out = actor_.forward(obs);
  repeated_out_.resize(out.rows(), n * b);
  for (int draw = 0; draw < n; ++draw) repeated_out_.middleCols(draw * b, b) = out;
  sample_tanh_gaussian(repeated_out_, box_, rng_, &proposal_draw_, config_.head);
  actions->middleCols(first, n * b) = proposal_draw_.action;
  if (log_prob != nullptr) log_prob->middleCols(first, n * b) = proposal_draw_.log_prob;
}

void Sac::propose(const TransitionBatch& batch) {
  const int n = config_.cql.samples;
  const Eigen::Index b = batch.size();
  start_proposals(box_, rng_, batch.obs, n, &proposals_);
  draw_policy_actions(batch.obs, n, n * b, &proposals_.actions, &proposals_.log_density);
  draw_policy_actions(batch.next_obs, n, 2 * n * b, &proposals_.actions, &proposals_.log_density);
}

void Sac::pseudo_label(const TransitionBatch& batch) {
  const int n = config_.mcq.samples;
  const Eigen::Index b = batch.size();
  ood_.states.resize(batch.obs.rows(), 2 * n * b);  // no-op at a fixed batch size
  ood_.actions.resize(box_.dim(), 2 * n * b);
  ood_.targets.resize(1, 2 * n * b);
  for (int group = 0; group < 2; ++group) {
    const auto& states = group == 0 ? batch.obs : batch.next_obs;
    const Eigen::Index first = group * n * b;
    for (int draw = 0; draw < n; ++draw) ood_.states.middleCols(first + draw * b, b) = states;
    draw_policy_actions(states, n, first, &ood_.actions, nullptr);
    vae_->sample(states, n, rng_, &behaviour_actions_);
    critics_.values(ood_.states.middleCols(first, n * b), behaviour_actions_, b, &behaviour_q_);
    pseudo_targets(behaviour_q_, n, &state_targets_);
    for (int draw = 0; draw < n; ++draw) ood_.targets.middleCols(first + draw * b, b) = state_targets_;
  }
}

float Sac::alpha() const { return std::exp(log_alpha_[0]); }

UpdateStats Sac::update(const TransitionBatch& batch) {
  UpdateStats stats;
  const float alpha = this->alpha();
  const Eigen::Index b = batch.size();

  // Critics: a' ~ π(s'), the entropy bonus inside the bootstrap, the ES penalty on the ensemble.
  sample_tanh_gaussian(actor_.forward(batch.next_obs), box_, rng_, &draw_, config_.head);
  random_subset(config_.target_subset, rng_, &subset_pool_, &subset_);
  // With a subset, the whole ensemble's disagreement (8 more target critics for REDQ) is measured on the actor's
  // updates only: once per env step at REDQ's UTD of 20.
  const bool actor_step = (updates_ + 1) % config_.policy_delay == 0;
  stats.ensemble_std =
      critics_.next_value(batch.next_obs, draw_.action, config_.es, subset_, actor_step, &next_value_);
  next_value_ -= alpha * draw_.log_prob;
  target_.resize(1, b);
  bootstrap_target(batch.reward, batch.terminated, next_value_, config_.gamma, target_);
  const CriticRegularizer* reg = nullptr;
  if (config_.cql.weight > 0.0f) {
    propose(batch);
    reg = &proposals_;
  }
  if (vae_) {
    vae_->train_step(batch.obs, batch.action, rng_);
    pseudo_label(batch);
    reg = &ood_;
  }
  stats.critic_loss = critics_.regress(batch.obs, batch.action, target_, &stats.q_mean, reg);
  critics_.update_targets(config_.tau);

  ++updates_;
  if (!actor_step) return stats;
  // Actor: L = mean_j [α·log π(ã_j|s_j) − λ·mean_k Q_k(s_j, ã_j)] (min_k with actor_on_min), ã reparameterized;
  // SAC+BC (bc_alpha > 0) adds TD3+BC's cloning term on ã, λ = 1 otherwise.
  sample_tanh_gaussian(actor_.forward(batch.obs), box_, rng_, &draw_, config_.head);
  const bool bc = config_.bc_alpha > 0.0f;
  float mean_abs_q = 0.0f;
  const float q = config_.actor_on_min
                      ? critics_.min_q_action_gradient(batch.obs, draw_.action, &grad_action_)
                      : critics_.mean_q_action_gradient(batch.obs, draw_.action, &grad_action_, 0,
                                                        bc ? &mean_abs_q : nullptr);
  const float lambda = bc_lambda(config_.bc_alpha, mean_abs_q);
  grad_action_ *= -lambda / static_cast<float>(b);
  const float bc_loss = bc ? add_bc_gradient(draw_.action, batch.action, nullptr, &bc_diff_, &grad_action_) : 0.0f;
  grad_log_prob_.setConstant(1, b, alpha / static_cast<float>(b));
  tanh_gaussian_backward(draw_, box_, grad_action_, grad_log_prob_, &grad_out_);
  actor_.backward_params(grad_out_);
  actor_opt_.step(actor_.params(), actor_.grads(), &pool_);
  stats.actor_loss = alpha * draw_.log_prob.mean() - lambda * q + bc_loss;

  if (config_.auto_alpha) {
    grad_log_alpha_[0] = temperature_gradient(draw_.log_prob, config_.target_entropy);
    alpha_opt_.step(log_alpha_, grad_log_alpha_);
  }
  return stats;
}

void Sac::save(BinaryWriter& w) const {
  w.pod<int64_t>(updates_);
  rng_.save(w);
  save_params(w, actor_);
  actor_opt_.save(w.stream());
  critics_.save(w);
  w.pod<float>(log_alpha_[0]);
  alpha_opt_.save(w.stream());
  if (vae_) vae_->save(w);
}

void Sac::load(BinaryReader& r) {
  updates_ = r.pod<int64_t>("sac updates");
  rng_.load(r);
  load_params(r, actor_, "actor");
  actor_opt_.load(r.stream());
  critics_.load(r);
  log_alpha_[0] = r.pod<float>("log alpha");
  alpha_opt_.load(r.stream());
  if (vae_) vae_->load(r);
}

}  // namespace es
