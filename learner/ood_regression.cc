#include "learner/ood_regression.h"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace es {

void pseudo_targets(const Eigen::Ref<const Matrix>& q, int n, Matrix* target) {
  if (n < 1 || q.cols() % n != 0)
    throw std::invalid_argument("pseudo targets: " + std::to_string(q.cols()) + " columns are not " +
                                std::to_string(n) + " draws per state");
  const Eigen::Index b = q.cols() / n;
  target->resize(1, b);
  for (Eigen::Index j = 0; j < b; ++j) {
    float low = std::numeric_limits<float>::infinity();
    for (Eigen::Index k = 0; k < q.rows(); ++k) {
      float best = q(k, j);
      for (int d = 1; d < n; ++d) best = std::max(best, q(k, d * b + j));
      low = std::min(low, best);
    }
    (*target)(0, j) = low;
  }
}

float OodRegression::add_loss(const Eigen::Ref<const Matrix>& q, Eigen::Index batch, Matrix* grad) const {
  const Eigen::Index n = q.cols() - batch;
  if (n != targets.cols()) throw std::invalid_argument("ood regression: the values do not match the targets");
  const float scale = (1.0f - lambda) / static_cast<float>(n);
  double loss = 0.0;
  for (Eigen::Index c = 0; c < n; ++c) {
    const float d = q(0, batch + c) - targets(0, c);
    loss += static_cast<double>(d) * d;
    (*grad)(0, batch + c) += 2.0f * scale * d;
  }
  return static_cast<float>(scale * loss);
}

}  // namespace es
