#pragma once
// Element-wise activations over features × batch matrices. Every activation's derivative is written in terms of
// its output, so the backward pass needs only the post-activation values.

#include <string_view>

#include <Eigen/Core>

#include "common/nn/types.h"

namespace es::nn {

// The numeric values are written into checkpoints, so they must never be renumbered.
enum class Activation { kIdentity = 0, kRelu = 1, kElu = 2, kTanh = 3 };

// out = f(pre). out may be pre itself (the work is element-wise).
void apply_activation(Activation activation, const Eigen::Ref<const Matrix>& pre, Eigen::Ref<Matrix> out);

// grad_pre = grad_post ⊙ f'(pre), given post = f(pre). grad_pre may be grad_post itself.
// ELU uses alpha = 1; ReLU's derivative at exactly 0 is taken as 0, as PyTorch does.
void activation_backward(Activation activation, const Eigen::Ref<const Matrix>& post,
                         const Eigen::Ref<const Matrix>& grad_post, Eigen::Ref<Matrix> grad_pre);

// Names are "identity", "relu", "elu", "tanh"; an unknown name throws std::invalid_argument.
Activation activation_from_string(std::string_view name);
std::string_view to_string(Activation activation);

}  // namespace es::nn
