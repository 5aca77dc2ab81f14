#pragma once
// The Ensemble Std (ES) target (Soffair & Katz): the bootstrapped value is the ensemble minimum penalized by the
// ensemble's disagreement,
//   y = r + γ·(1 − terminated)·[min_i Q'_i(s', a') − α·std_i Q'_i(s', a')].
// Pure functions over Eigen matrices; no allocation when the outputs are already sized.

#include "common/types.h"

namespace es {

enum class EsStdMode {
  kPerSample,  // the paper's Eq. 3: each sample is penalized by its own std over the K critics
  kBatchMean,  // the authors' public code: one std per batch, the mean of the per-sample stds
};

struct EsConfig {
  float alpha = 0.0f;                      // penalty weight α; 0 gives the plain clipped (min over K) target
  EsStdMode std_mode = EsStdMode::kPerSample;
  bool sample_std = true;                  // divide by K−1 (torch.std's default) rather than K
};

// next_value (1 x B): next_value(j) = min_i q_next(i, j) − α·std_j, for q_next of shape K x B (K ≥ 2). Returns the
// ensemble disagreement of this batch, mean_j std_j, which is logged every update (the paper's Figure 1).
float penalized_next_value(const Eigen::Ref<const Matrix>& q_next, const EsConfig& config,
                           Eigen::Ref<Matrix> next_value);

// y = r + γ·(1 − terminated)·next_value. A time-limit truncation is not terminal and so still bootstraps.
// Every argument is 1 x B.
void bootstrap_target(const Eigen::Ref<const Matrix>& reward, const Eigen::Ref<const Matrix>& terminated,
                      const Eigen::Ref<const Matrix>& next_value, float gamma, Eigen::Ref<Matrix> y);

}  // namespace es
