#include "learner/es_target.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace es {

float penalized_next_value(const Eigen::Ref<const Matrix>& q_next, const EsConfig& config,
                           Eigen::Ref<Matrix> next_value) {
  const Eigen::Index k = q_next.rows();
  const Eigen::Index batch = q_next.cols();
  if (k < 2) throw std::invalid_argument("es target: need at least 2 critics, got " + std::to_string(k));
  if (next_value.rows() != 1 || next_value.cols() != batch)
    throw std::invalid_argument("es target: next_value has the wrong batch size");
  const float inv_k = 1.0f / static_cast<float>(k);
  const float inv_dof = 1.0f / static_cast<float>(config.sample_std ? k - 1 : k);
  double std_sum = 0.0;
  // Stash per-sample stds in next_value first; the batch-mean mode needs them all before penalizing.
  for (Eigen::Index j = 0; j < batch; ++j) {
    const auto q = q_next.col(j);
    const float mean = q.sum() * inv_k;
    const float var = (q.array() - mean).square().sum() * inv_dof;
    const float sd = std::sqrt(var);
    std_sum += sd;
    next_value(0, j) = sd;
  }
  const auto mean_std = static_cast<float>(std_sum / static_cast<double>(batch));
  for (Eigen::Index j = 0; j < batch; ++j) {
    const float sd = config.std_mode == EsStdMode::kPerSample ? next_value(0, j) : mean_std;
    next_value(0, j) = q_next.col(j).minCoeff() - config.alpha * sd;
  }
  return mean_std;
}

void bootstrap_target(const Eigen::Ref<const Matrix>& reward, const Eigen::Ref<const Matrix>& terminated,
                      const Eigen::Ref<const Matrix>& next_value, float gamma, Eigen::Ref<Matrix> y) {
  y.array() = reward.array() + gamma * (1.0f - terminated.array()) * next_value.array();
}

}  // namespace es
