#pragma once
// The tanh-squashed Gaussian policy head of SAC and REDQ as pure functions over a batch: reparameterized sampling
// a = mid + half_range ⊙ tanh(μ + σ⊙ε) with its log-probability (tanh and box-scaling corrections included),
// and the backward pass from dL/da and dL/dlog π to the network's output [μ; log σ].

#include <limits>

#include "common/action_box.h"
#include "common/policy.h"
#include "common/rng.h"
#include "common/types.h"

namespace es {

// Where the head clamps its outputs before use; no gradient passes a clamp. SAC's and REDQ's references clamp log σ
// to [−20, 2] only; rlkit's lineage (MCQ's reference among it) clamps log σ to [−5, 2] and the mean to [−9, 9].
struct TanhGaussianLimits {
  float log_std_min = kLogStdMin;
  float log_std_max = kLogStdMax;
  float mean_bound = std::numeric_limits<float>::infinity();
};
inline constexpr TanhGaussianLimits kRlkitLimits{.log_std_min = -5.0f, .log_std_max = 2.0f, .mean_bound = 9.0f};

// One batch's draw, with what the backward pass needs. Sized once per batch size.
struct TanhGaussianDraw {
  Matrix noise;        // ε (act x B)
  Matrix std;          // σ = exp(clamp(log σ)) (act x B)
  Matrix squashed;     // tanh(clamp(μ) + σ⊙ε) (act x B)
  Matrix clamped;      // 1 where log σ was inside its clamp (the gradient passes), else 0 (act x B)
  Matrix mean_inside;  // the same for μ (act x B)
  Matrix action;       // in the box (act x B)
  Matrix log_prob;     // log π(a|s) (1 x B)
};

// Fills draw->noise with N(0, 1) draws from rng, then evaluates the head on net_out (2·act x B: μ rows, then log σ).
void sample_tanh_gaussian(const Eigen::Ref<const Matrix>& net_out, const ActionBox& box, Rng& rng,
                          TanhGaussianDraw* draw, const TanhGaussianLimits& limits = {});
// The same with the noise already in draw->noise (finite-difference tests hold ε fixed this way).
void evaluate_tanh_gaussian(const Eigen::Ref<const Matrix>& net_out, const ActionBox& box, TanhGaussianDraw* draw,
                            const TanhGaussianLimits& limits = {});
// dL/d(net_out) (2·act x B) from dL/da (act x B) and dL/dlog π (1 x B), with ε held fixed (reparameterization).
void tanh_gaussian_backward(const TanhGaussianDraw& draw, const ActionBox& box,
                            const Eigen::Ref<const Matrix>& grad_action, const Eigen::Ref<const Matrix>& grad_log_prob,
                            Matrix* grad_net_out);

// SAC's temperature loss is −log α · mean(log π + H̄) with log π detached; its gradient w.r.t. log α:
float temperature_gradient(const Eigen::Ref<const Matrix>& log_prob, float target_entropy);

}  // namespace es
