#include "learner/behavior_vae.h"

#include <algorithm>
#include <stdexcept>

#include "learner/critic_ensemble.h"  // save_params, load_params

namespace es {
namespace {

constexpr float kLogStdMin = -4.0f, kLogStdMax = 15.0f;
constexpr float kSampleClip = 0.5f;

}  // namespace

BehaviorVae::BehaviorVae(int obs_dim, ActionBox box, BehaviorVaeConfig config, Rng& init_rng, nn::ThreadPool* pool)
    : box_(std::move(box)),
      obs_dim_(obs_dim),
      latent_(2 * box_.dim()),
      encoder_({.input_dim = obs_dim + box_.dim(), .hidden = config.hidden, .output_dim = 2 * latent_}),
      decoder_({.input_dim = obs_dim + latent_,
                .hidden = config.hidden,
                .output_dim = box_.dim(),
                .output_activation = nn::Activation::kTanh}),
      encoder_opt_(encoder_.num_params(), {.lr = config.lr}),
      decoder_opt_(decoder_.num_params(), {.lr = config.lr}),
      pool_(pool) {
  encoder_.init_default(init_rng);
  decoder_.init_default(init_rng);
  encoder_.set_thread_pool(pool);
  decoder_.set_thread_pool(pool);
}

float BehaviorVae::train_step(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action, Rng& rng) {
  noise_.resize(latent_, obs.cols());
  for (Eigen::Index i = 0; i < noise_.size(); ++i) noise_(i) = static_cast<float>(rng.normal());
  return train_step_with_noise(obs, action, noise_);
}

float BehaviorVae::train_step_with_noise(const Eigen::Ref<const Matrix>& obs, const Eigen::Ref<const Matrix>& action,
                                         const Eigen::Ref<const Matrix>& noise) {
  const Eigen::Index b = obs.cols();
  const auto n = static_cast<float>(b);
  encoder_input_.resize(obs_dim_ + box_.dim(), b);  // no-op at a fixed batch size
  encoder_input_.topRows(obs_dim_) = obs;
  encoder_input_.bottomRows(box_.dim()) = action;
  const Matrix& enc = encoder_.forward_view(encoder_input_);
  const auto raw_log_std = enc.bottomRows(latent_).array();
  clamped_ = ((raw_log_std >= kLogStdMin) && (raw_log_std <= kLogStdMax)).cast<float>();
  mean_ = enc.topRows(latent_);
  const auto log_std = raw_log_std.max(kLogStdMin).min(kLogStdMax);
  std_ = log_std.exp();
  // KL(N(μ, σ²) ‖ N(0, 1)) = (μ² + σ² − 1)/2 − log σ per latent dimension, log σ as the encoder gave it.
  const float kl = ((mean_.array().square() + std_.array().square() - 1.0f) * 0.5f - log_std).sum() / n;

  decoder_input_.resize(obs_dim_ + latent_, b);
  decoder_input_.topRows(obs_dim_) = obs;
  decoder_input_.bottomRows(latent_) = mean_.array() + std_.array() * noise.array();
  const Matrix& squashed = decoder_.forward_view(decoder_input_);
  // â − a = mid + h ⊙ t − a; dL/dt = 2(â − a) ⊙ h / B.
  grad_decoder_out_ = ((squashed.array().colwise() * box_.half_range.array()).colwise() + box_.mid.array()) -
                      action.array();
  const float recon = grad_decoder_out_.squaredNorm() / n;
  // (The factor goes through a member: Eigen would evaluate the expression into a heap temporary.)
  grad_scale_ = box_.half_range * (2.0f / n);
  grad_decoder_out_.array().colwise() *= grad_scale_.array();
  const auto grad_z = decoder_.backward(grad_decoder_out_, /*want_param_grads=*/true, /*first_input_row=*/obs_dim_);
  // z = μ + σε: dL/dμ = dL/dz + μ/B; dL/dlog σ = (dL/dz ⊙ σε + (σ² − 1)/B), zero outside the clamp.
  grad_encoder_out_.resize(2 * latent_, b);
  grad_encoder_out_.topRows(latent_) = grad_z.array() + mean_.array() / n;
  grad_encoder_out_.bottomRows(latent_) =
      (grad_z.array() * std_.array() * noise.array() + (std_.array().square() - 1.0f) / n) * clamped_.array();
  decoder_opt_.step(decoder_.params(), decoder_.grads(), pool_);
  encoder_.backward_params(grad_encoder_out_);
  encoder_opt_.step(encoder_.params(), encoder_.grads(), pool_);
  return recon + kl;
}

void BehaviorVae::sample(const Eigen::Ref<const Matrix>& obs, int n, Rng& rng, Matrix* action) {
  const Eigen::Index b = obs.cols();
  action->resize(box_.dim(), n * b);
  decoder_input_.resize(obs_dim_ + latent_, b);
  decoder_input_.topRows(obs_dim_) = obs;
  for (int draw = 0; draw < n; ++draw) {
    for (Eigen::Index j = 0; j < b; ++j)
      for (int l = 0; l < latent_; ++l)
        decoder_input_(obs_dim_ + l, j) = std::clamp(static_cast<float>(rng.normal()), -kSampleClip, kSampleClip);
    const Matrix& squashed = decoder_.forward_view(decoder_input_);
    action->middleCols(draw * b, b) =
        (squashed.array().colwise() * box_.half_range.array()).colwise() + box_.mid.array();
  }
}

void BehaviorVae::save(BinaryWriter& w) const {
  save_params(w, encoder_);
  save_params(w, decoder_);
  encoder_opt_.save(w.stream());
  decoder_opt_.save(w.stream());
}

void BehaviorVae::load(BinaryReader& r) {
  load_params(r, encoder_, "behaviour encoder");
  load_params(r, decoder_, "behaviour decoder");
  encoder_opt_.load(r.stream());
  decoder_opt_.load(r.stream());
}

}  // namespace es
