#include "common/policy.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace es {

nn::MlpSpec deterministic_policy_spec(int obs_dim, int act_dim, const std::vector<int>& hidden) {
  return {.input_dim = obs_dim,
          .hidden = hidden,
          .output_dim = act_dim,
          .hidden_activation = nn::Activation::kRelu,
          .output_activation = nn::Activation::kTanh};
}

nn::MlpSpec gaussian_policy_spec(int obs_dim, int act_dim, const std::vector<int>& hidden) {
  return {.input_dim = obs_dim, .hidden = hidden, .output_dim = 2 * act_dim};
}

std::vector<int> layer_widths(const nn::MlpSpec& spec) {
  std::vector<int> widths{spec.input_dim};
  widths.insert(widths.end(), spec.hidden.begin(), spec.hidden.end());
  widths.push_back(spec.output_dim);
  return widths;
}

nn::MlpSpec policy_spec_from_widths(const std::vector<int>& widths, int act_dim) {
  if (widths.size() < 2) throw std::invalid_argument("policy: need at least input and output widths");
  const std::vector<int> hidden(widths.begin() + 1, widths.end() - 1);
  if (widths.back() == act_dim) return deterministic_policy_spec(widths.front(), act_dim, hidden);
  if (widths.back() == 2 * act_dim) return gaussian_policy_spec(widths.front(), act_dim, hidden);
  throw std::invalid_argument("policy: output width " + std::to_string(widths.back()) + " fits neither a " +
                              std::to_string(act_dim) + "-dimensional deterministic nor a Gaussian head");
}

Policy::Policy(nn::MlpSpec net, ActionBox box)
    : net_(std::move(net)),
      box_(std::move(box)),
      head_(net_.spec().output_dim == 2 * box_.dim() ? PolicyHead::kTanhGaussian : PolicyHead::kDeterministic),
      obs_(obs_dim(), 1) {
  if (net_.spec().output_dim != box_.dim() && head_ != PolicyHead::kTanhGaussian)
    throw std::invalid_argument("policy: network outputs " + std::to_string(net_.spec().output_dim) +
                                " values for a " + std::to_string(box_.dim()) + "-dimensional action box");
}

void Policy::set_params(std::span<const float> params) {
  if (static_cast<int>(params.size()) != net_.num_params())
    throw std::invalid_argument("policy: got " + std::to_string(params.size()) + " parameters, expected " +
                                std::to_string(net_.num_params()));
  net_.params() = Eigen::Map<const Vector>(params.data(), static_cast<Eigen::Index>(params.size()));
}

void Policy::normalize_inputs(const Vector& mean, const Vector& scale) {
  if (mean.size() != obs_dim() || scale.size() != obs_dim())
    throw std::invalid_argument("policy: input normalization of " + std::to_string(mean.size()) + " and " +
                                std::to_string(scale.size()) + " values for " + std::to_string(obs_dim()) +
                                " observation values");
  input_mean_ = mean;
  input_scale_ = scale;
}

const Matrix& Policy::forward(std::span<const double> obs, int n) {
  if (n < 1 || obs.size() != static_cast<size_t>(n) * static_cast<size_t>(obs_dim()))
    throw std::invalid_argument("policy: got " + std::to_string(obs.size()) + " observation values for " +
                                std::to_string(n) + " observations of " + std::to_string(obs_dim()));
  if (obs_.cols() != n) obs_.resize(obs_dim(), n);  // a constant n allocates once
  const bool normalized = input_mean_.size() > 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < obs_dim(); ++i) {
      const float x = static_cast<float>(obs[static_cast<size_t>(j * obs_dim() + i)]);
      // Element by element rather than as an Eigen expression, whose full-width packets would bring 512-bit
      // arithmetic back into acting where the CPU slows after it (nn/gemm.h's acting_packets); the float operations
      // are the same.
      obs_(i, j) = normalized ? (x - input_mean_[i]) / input_scale_[i] : x;
    }
  return net_.forward(obs_);
}

void Policy::act(std::span<const double> obs, int n, std::span<double> action) {
  const Matrix& out = forward(obs, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < act_dim(); ++i) {
      const float squashed = head_ == PolicyHead::kDeterministic ? out(i, j) : std::tanh(out(i, j));
      action[static_cast<size_t>(j * act_dim() + i)] = box_.mid[i] + box_.half_range[i] * squashed;
    }
}

void Policy::sample(std::span<const double> obs, int n, Rng& rng, std::span<double> action) {
  if (head_ == PolicyHead::kDeterministic) return act(obs, n, action);
  const Matrix& out = forward(obs, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < act_dim(); ++i) {
      const float log_std = std::clamp(out(act_dim() + i, j), kLogStdMin, kLogStdMax);
      const double u = out(i, j) + std::exp(log_std) * rng.normal();
      action[static_cast<size_t>(j * act_dim() + i)] = box_.mid[i] + box_.half_range[i] * std::tanh(u);
    }
}

}  // namespace es
