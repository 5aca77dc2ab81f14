#include "learner/conservative_penalty.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace es {

float add_conservative_penalty(const Eigen::Ref<const Matrix>& q, const Eigen::Ref<const Matrix>& log_density,
                               float weight, Matrix* grad_q) {
  const Eigen::Index b = q.cols() - log_density.cols();
  if (b <= 0 || log_density.cols() % b != 0 || grad_q->cols() != q.cols())
    throw std::invalid_argument("conservative penalty: q has " + std::to_string(q.cols()) + " columns, " +
                                std::to_string(log_density.cols()) + " proposals do not fit it");
  const Eigen::Index s = log_density.cols() / b;
  const float per_state = weight / static_cast<float>(b);
  double total = 0.0;
  for (Eigen::Index j = 0; j < b; ++j) {
    // Stable log-sum-exp over the state's proposals; its softmax is the gradient.
    float top = -std::numeric_limits<float>::infinity();
    for (Eigen::Index n = 0; n < s; ++n) top = std::max(top, q(0, b + n * b + j) - log_density(0, n * b + j));
    double sum = 0.0;
    for (Eigen::Index n = 0; n < s; ++n) sum += std::exp(q(0, b + n * b + j) - log_density(0, n * b + j) - top);
    const double lse = top + std::log(sum);
    for (Eigen::Index n = 0; n < s; ++n)
      (*grad_q)(0, b + n * b + j) +=
          per_state * static_cast<float>(std::exp(q(0, b + n * b + j) - log_density(0, n * b + j) - lse));
    (*grad_q)(0, j) -= per_state;
    total += lse - q(0, j);
  }
  return static_cast<float>(weight * total / static_cast<double>(b));
}

void uniform_proposals(const ActionBox& box, Rng& rng, Eigen::Index first, Eigen::Index count,
                       ConservativePenalty* p) {
  const float log_mu = -(box.high - box.low).array().log().sum();
  for (Eigen::Index c = first; c < first + count; ++c) {
    for (int i = 0; i < box.dim(); ++i) p->actions(i, c) = static_cast<float>(rng.uniform(box.low[i], box.high[i]));
    p->log_density(0, c) = log_mu;
  }
}

void start_proposals(const ActionBox& box, Rng& rng, const Eigen::Ref<const Matrix>& obs, int n,
                     ConservativePenalty* p) {
  const Eigen::Index b = obs.cols();
  p->states.resize(obs.rows(), 3 * n * b);
  for (int block = 0; block < 3 * n; ++block) p->states.middleCols(block * b, b) = obs;
  p->actions.resize(box.dim(), 3 * n * b);
  p->log_density.resize(1, 3 * n * b);
  uniform_proposals(box, rng, 0, n * b, p);
}

void gaussian_proposals(const Eigen::Ref<const Matrix>& mean, const Vector& sigma, const ActionBox& box, Rng& rng,
                        int n, Eigen::Index first, ConservativePenalty* p) {
  const auto half_log_2pi = static_cast<float>(0.5 * std::log(2.0 * std::numbers::pi));
  const float log_norm = -(sigma.array().log().sum() + half_log_2pi * static_cast<float>(box.dim()));
  const Eigen::Index b = mean.cols();
  for (int draw = 0; draw < n; ++draw)
    for (Eigen::Index j = 0; j < b; ++j) {
      const Eigen::Index c = first + draw * b + j;
      float log_mu = log_norm;
      for (int i = 0; i < box.dim(); ++i) {
        const auto eps = static_cast<float>(rng.normal());
        p->actions(i, c) = std::clamp(mean(i, j) + sigma[i] * eps, box.low[i], box.high[i]);
        log_mu -= 0.5f * eps * eps;
      }
      p->log_density(0, c) = log_mu;
    }
}

}  // namespace es
