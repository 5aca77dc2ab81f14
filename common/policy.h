#pragma once
// The acting half of an agent, as actors and the evaluator hold it: a network and the map onto the action box.
// Its parameters are one flat float array — exactly what the learner publishes and checkpoints.

#include <span>

#include "common/action_box.h"
#include "common/nn/mlp.h"

namespace es {

// A deterministic policy: action = mid + half_range ⊙ tanh(net(obs)) (TD3's max_action·tanh head).
// Not thread-safe; act() allocates nothing.
class Policy {
 public:
  Policy(nn::MlpSpec net, ActionBox box);

  int obs_dim() const { return net_.spec().input_dim; }
  int act_dim() const { return box_.dim(); }
  const ActionBox& box() const { return box_; }
  int num_params() const { return net_.num_params(); }
  Eigen::Map<const Vector> params() const { return net_.params(); }
  // Throws std::invalid_argument when the size differs from num_params().
  void set_params(std::span<const float> params);

  void act(std::span<const double> obs, std::span<double> action);

 private:
  nn::Mlp net_;
  ActionBox box_;
  Matrix obs_;
};

// The actor network spec every agent in es-rl uses for a deterministic head: tanh on the output.
nn::MlpSpec deterministic_policy_spec(int obs_dim, int act_dim, const std::vector<int>& hidden);

}  // namespace es
