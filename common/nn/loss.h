#pragma once
// Losses as pure functions over features × batch matrices, each returning the loss and writing its gradient.

#include <Eigen/Core>

#include "common/nn/types.h"

namespace es::nn {

// Mean over all elements of (pred - target)², PyTorch's reduction="mean"; grad_pred receives dL/d(pred).
// grad_pred may alias pred. Throws std::invalid_argument on a shape mismatch.
float mse_loss(const Eigen::Ref<const Matrix>& pred, const Eigen::Ref<const Matrix>& target,
               Eigen::Ref<Matrix> grad_pred);

}  // namespace es::nn
