#pragma once
// The acting half of an agent, as actors and the evaluator hold it: a network and the map onto the action box.
// Its parameters are one flat float array — exactly what the learner publishes and checkpoints.

#include <span>
#include <vector>

#include "common/action_box.h"
#include "common/nn/mlp.h"
#include "common/rng.h"

namespace es {

// How the network's output becomes an action. The head follows from the output width, so a policy can be rebuilt
// from its layer widths alone (as actors do from published weights).
enum class PolicyHead {
  kDeterministic,  // act_dim outputs through tanh: action = mid + half_range ⊙ tanh-output (TD3)
  kTanhGaussian,   // 2·act_dim outputs (mean, log-std): action = mid + half_range ⊙ tanh(mean + std·ε) (SAC)
};

// The log-std clamp of the tanh-Gaussian head (the SAC reference's bounds).
constexpr float kLogStdMin = -20.0f;
constexpr float kLogStdMax = 2.0f;

nn::MlpSpec deterministic_policy_spec(int obs_dim, int act_dim, const std::vector<int>& hidden);
nn::MlpSpec gaussian_policy_spec(int obs_dim, int act_dim, const std::vector<int>& hidden);
// input, hidden..., output.
std::vector<int> layer_widths(const nn::MlpSpec& spec);
// The spec a policy with these widths has; throws std::invalid_argument unless the output is act_dim or 2·act_dim.
nn::MlpSpec policy_spec_from_widths(const std::vector<int>& widths, int act_dim);

// Not thread-safe; act() and sample() allocate nothing.
class Policy {
 public:
  Policy(nn::MlpSpec net, ActionBox box);

  PolicyHead head() const { return head_; }
  const nn::MlpSpec& spec() const { return net_.spec(); }
  int obs_dim() const { return net_.spec().input_dim; }
  int act_dim() const { return box_.dim(); }
  const ActionBox& box() const { return box_; }
  int num_params() const { return net_.num_params(); }
  Eigen::Map<const Vector> params() const { return net_.params(); }
  // Throws std::invalid_argument when the size differs from num_params().
  void set_params(std::span<const float> params);
  // The network then sees (obs − mean) / scale, per dimension: the state normalization an offline learner
  // trained with (TD3+BC). Throws std::invalid_argument unless both have obs_dim entries.
  void normalize_inputs(const Vector& mean, const Vector& scale);
  const Vector& input_mean() const { return input_mean_; }    // empty when not normalized
  const Vector& input_scale() const { return input_scale_; }

  // The deterministic action (evaluation): the tanh output, or tanh of the Gaussian mean.
  void act(std::span<const double> obs, std::span<double> action) { act(obs, 1, action); }
  // An exploratory draw from a tanh-Gaussian head; a deterministic head returns act() (its noise is the actor's).
  void sample(std::span<const double> obs, Rng& rng, std::span<double> action) { sample(obs, 1, rng, action); }
  // The same for n observations at once (obs: n × obs_dim values, one observation after another; action: n ×
  // act_dim), in one batched forward pass. Each action is bit for bit what act() gives its observation alone
  // (es::nn::Gemm computes a column the same at any batch), but for a one-dimensional action, up to float
  // rounding (its output layer takes Eigen's matrix-vector kernel); sample() draws observation by observation, as
  // n single calls would.
  void act(std::span<const double> obs, int n, std::span<double> action);
  void sample(std::span<const double> obs, int n, Rng& rng, std::span<double> action);

 private:
  const Matrix& forward(std::span<const double> obs, int n);

  nn::Mlp net_;
  ActionBox box_;
  PolicyHead head_;
  Matrix obs_;
  Vector input_mean_, input_scale_;  // empty: the observation as it is
};

}  // namespace es
