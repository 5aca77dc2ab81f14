#pragma once
// Helpers shared by the es::nn tests: random data and central-difference gradient checks done in double.

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/types.h"
#include "common/rng.h"

namespace es::nn::testing {

inline Matrix random_matrix(Rng& rng, Eigen::Index rows, Eigen::Index cols, double lo = -1.0, double hi = 1.0) {
  Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.uniform(lo, hi));
  return m;
}

// Σ weights ⊙ y in double: a linear probe whose gradient with respect to y is exactly weights.
inline double probe(const Matrix& y, const Matrix& weights) {
  return (y.cast<double>().array() * weights.cast<double>().array()).sum();
}

struct GradCheck {
  float eps = 1e-2f;
  double atol = 1e-3;
  double rtol = 1e-2;
  // For piecewise-linear functions: skip a coordinate whose two one-sided slopes disagree by more than this,
  // since the ±eps probe then straddles a kink. Negative means never skip.
  double kink_tol = -1.0;
};

struct GradCheckResult {
  int checked = 0;
  int skipped = 0;
  double max_abs_error = 0.0;
};

// Checks analytic[i] against (f(v[i] + eps) - f(v[i] - eps)) / (2 eps) for each index i, perturbing v in place
// and restoring it. The denominator is the step float arithmetic actually took.
inline GradCheckResult check_gradient(float* v, const Eigen::VectorXd& analytic,
                                      const std::vector<Eigen::Index>& indices, const std::function<double()>& f,
                                      const GradCheck& opt) {
  GradCheckResult result;
  const double f0 = opt.kink_tol >= 0.0 ? f() : 0.0;
  for (Eigen::Index i : indices) {
    const float orig = v[i];
    const float up = orig + opt.eps;
    const float down = orig - opt.eps;
    v[i] = up;
    const double f_up = f();
    v[i] = down;
    const double f_down = f();
    v[i] = orig;
    if (opt.kink_tol >= 0.0 && std::abs((f_up - f0) - (f0 - f_down)) > opt.kink_tol) {
      ++result.skipped;
      continue;
    }
    const double numeric = (f_up - f_down) / (static_cast<double>(up) - static_cast<double>(down));
    const double err = std::abs(numeric - analytic[i]);
    result.max_abs_error = std::max(result.max_abs_error, err);
    ++result.checked;
    EXPECT_LE(err, opt.atol + opt.rtol * std::abs(analytic[i]))
        << "coordinate " << i << ": analytic " << analytic[i] << ", numeric " << numeric;
  }
  return result;
}

inline std::vector<Eigen::Index> all_indices(Eigen::Index n) {
  std::vector<Eigen::Index> idx(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) idx[static_cast<size_t>(i)] = i;
  return idx;
}

}  // namespace es::nn::testing
