#include "common/policy.h"

#include <string>

namespace es {

nn::MlpSpec deterministic_policy_spec(int obs_dim, int act_dim, const std::vector<int>& hidden) {
  return {.input_dim = obs_dim,
          .hidden = hidden,
          .output_dim = act_dim,
          .hidden_activation = nn::Activation::kRelu,
          .output_activation = nn::Activation::kTanh};
}

Policy::Policy(nn::MlpSpec net, ActionBox box) : net_(std::move(net)), box_(std::move(box)), obs_(obs_dim(), 1) {
  if (net_.spec().output_dim != box_.dim())
    throw std::invalid_argument("policy: network outputs " + std::to_string(net_.spec().output_dim) +
                                " values for a " + std::to_string(box_.dim()) + "-dimensional action box");
}

void Policy::set_params(std::span<const float> params) {
  if (static_cast<int>(params.size()) != net_.num_params())
    throw std::invalid_argument("policy: got " + std::to_string(params.size()) + " parameters, expected " +
                                std::to_string(net_.num_params()));
  net_.params() = Eigen::Map<const Vector>(params.data(), static_cast<Eigen::Index>(params.size()));
}

void Policy::act(std::span<const double> obs, std::span<double> action) {
  for (int i = 0; i < obs_dim(); ++i) obs_(i, 0) = static_cast<float>(obs[i]);
  const Matrix& out = net_.forward(obs_);
  for (int i = 0; i < act_dim(); ++i) action[i] = box_.mid[i] + box_.half_range[i] * out(i, 0);
}

}  // namespace es
