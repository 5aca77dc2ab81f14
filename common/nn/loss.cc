#include "common/nn/loss.h"

#include <stdexcept>
#include <string>

namespace es::nn {

float mse_loss(const Eigen::Ref<const Matrix>& pred, const Eigen::Ref<const Matrix>& target,
               Eigen::Ref<Matrix> grad_pred) {
  if (pred.rows() != target.rows() || pred.cols() != target.cols() || pred.rows() != grad_pred.rows() ||
      pred.cols() != grad_pred.cols()) {
    throw std::invalid_argument("mse_loss: pred, target and grad_pred must share one shape (pred is " +
                                std::to_string(pred.rows()) + "x" + std::to_string(pred.cols()) + ")");
  }
  const Eigen::Index n = pred.size();
  if (n == 0) throw std::invalid_argument("mse_loss: empty input");
  // Summed in double: a float sum over a large batch loses the digits that small late-training losses live in.
  const double sum_sq = (pred - target).cast<double>().squaredNorm();
  // Written after the loss is read, so grad_pred may alias pred.
  grad_pred.array() = (pred.array() - target.array()) * (2.0f / static_cast<float>(n));
  return static_cast<float>(sum_sq / static_cast<double>(n));
}

}  // namespace es::nn
