#include "learner/tanh_gaussian.h"

#include <cmath>
#include <numbers>

namespace es {
namespace {

// Keeps log(1 − tanh²) finite where tanh saturates (the SAC reference's epsilon).
constexpr float kTanhEpsilon = 1e-6f;

}  // namespace

void sample_tanh_gaussian(const Eigen::Ref<const Matrix>& net_out, const ActionBox& box, Rng& rng,
                          TanhGaussianDraw* draw, const TanhGaussianLimits& limits) {
  draw->noise.resize(box.dim(), net_out.cols());
  for (Eigen::Index j = 0; j < draw->noise.size(); ++j) draw->noise(j) = static_cast<float>(rng.normal());
  evaluate_tanh_gaussian(net_out, box, draw, limits);
}

void evaluate_tanh_gaussian(const Eigen::Ref<const Matrix>& net_out, const ActionBox& box, TanhGaussianDraw* draw,
                            const TanhGaussianLimits& limits) {
  const int a = box.dim();
  const Eigen::Index b = net_out.cols();
  const auto raw_mean = net_out.topRows(a).array();
  const auto raw_log_std = net_out.bottomRows(a).array();
  const float m = limits.mean_bound;
  draw->mean_inside = ((raw_mean >= -m) && (raw_mean <= m)).cast<float>();
  const auto mean = raw_mean.max(-m).min(m);
  draw->clamped = ((raw_log_std >= limits.log_std_min) && (raw_log_std <= limits.log_std_max)).cast<float>();
  const auto log_std = raw_log_std.max(limits.log_std_min).min(limits.log_std_max);
  draw->std = log_std.exp();
  draw->squashed = (mean + draw->std.array() * draw->noise.array()).tanh();
  draw->action = (draw->squashed.array().colwise() * box.half_range.array()).colwise() + box.mid.array();
  // log N(u; μ, σ) = −ε²/2 − log σ − log √(2π); the change of variables a = mid + h·tanh(u) subtracts
  // log(1 − tanh² u) + log h per dimension.
  const float log_sqrt_2pi = 0.5f * std::log(2.0f * std::numbers::pi_v<float>);
  const float log_scale = box.half_range.array().log().sum();
  draw->log_prob.resize(1, b);
  draw->log_prob = ((-0.5f * draw->noise.array().square() - log_std - log_sqrt_2pi) -
                    (1.0f - draw->squashed.array().square() + kTanhEpsilon).log())
                       .colwise()
                       .sum()
                       .matrix() -
                   Matrix::Constant(1, b, log_scale);
}

void tanh_gaussian_backward(const TanhGaussianDraw& draw, const ActionBox& box,
                            const Eigen::Ref<const Matrix>& grad_action, const Eigen::Ref<const Matrix>& grad_log_prob,
                            Matrix* grad_net_out) {
  const int a = box.dim();
  const auto t = draw.squashed.array();
  const auto g_lp = grad_log_prob.replicate(a, 1).array();
  // Through a = mid + h·t, and log π's −log(1 − t² + eps) term: d/dt = 2t / (1 − t² + eps).
  const auto grad_t = (grad_action.array().colwise() * box.half_range.array()) +
                      g_lp * 2.0f * t / (1.0f - t.square() + kTanhEpsilon);
  const auto grad_u = grad_t * (1.0f - t.square());
  grad_net_out->resize(2 * a, draw.noise.cols());
  // u = μ + σε; the Gaussian term −ε²/2 is constant in μ at fixed ε. Zero outside the mean's clamp.
  grad_net_out->topRows(a) = grad_u * draw.mean_inside.array();
  // d u / d log σ = σε; log π also has −log σ directly. Zero outside the clamp.
  grad_net_out->bottomRows(a) = (grad_u * draw.std.array() * draw.noise.array() - g_lp) * draw.clamped.array();
}

float temperature_gradient(const Eigen::Ref<const Matrix>& log_prob, float target_entropy) {
  return -(log_prob.array() + target_entropy).mean();
}

}  // namespace es
