#include "common/transition.h"

#include <cmath>
#include <sstream>

namespace es {

void TransitionBatch::resize(int obs_dim, int act_dim, Eigen::Index n) {
  obs.resize(obs_dim, n);
  action.resize(act_dim, n);
  reward.resize(1, n);
  next_obs.resize(obs_dim, n);
  terminated.resize(1, n);
  truncated.resize(1, n);
}

namespace {

// Reports the first non-finite entry of m as "field[row, col] = value".
bool first_non_finite(const char* field, const Eigen::Ref<const Matrix>& m, std::string* error) {
  if (m.allFinite()) return false;  // vectorized: every batch a replay stores passes here
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      if (!std::isfinite(m(r, c))) {
        std::ostringstream os;
        os << field << "[" << r << ", transition " << c << "] = " << m(r, c) << " is not finite";
        *error = os.str();
        return true;
      }
  return false;
}

bool not_a_flag(const char* field, const Matrix& v, std::string* error) {
  for (Eigen::Index c = 0; c < v.cols(); ++c)
    if (v(c) != 0.0f && v(c) != 1.0f) {
      std::ostringstream os;
      os << field << "[transition " << c << "] = " << v(c) << " is not 0 or 1";
      *error = os.str();
      return true;
    }
  return false;
}

}  // namespace

// The messages are built only for a batch refused: every batch a replay stores comes here, and nearly all pass.
std::string validate(const TransitionBatch& b, int obs_dim, int act_dim) {
  const Eigen::Index n = b.size();
  if (b.obs.rows() != obs_dim || b.next_obs.rows() != obs_dim)
    return "observation dimension " + std::to_string(b.obs.rows()) + " (next " + std::to_string(b.next_obs.rows()) +
           "), expected " + std::to_string(obs_dim);
  if (b.action.rows() != act_dim)
    return "action dimension " + std::to_string(b.action.rows()) + ", expected " + std::to_string(act_dim);
  if (b.obs.cols() != n || b.action.cols() != n || b.next_obs.cols() != n || b.terminated.cols() != n ||
      b.truncated.cols() != n)
    return "fields disagree on the transition count (reward has " + std::to_string(n) + ")";
  std::string error;
  if (first_non_finite("obs", b.obs, &error) || first_non_finite("action", b.action, &error) ||
      first_non_finite("reward", b.reward, &error) || first_non_finite("next_obs", b.next_obs, &error) ||
      not_a_flag("terminated", b.terminated, &error) || not_a_flag("truncated", b.truncated, &error))
    return error;
  return {};
}

}  // namespace es
