#include "learner/divergence.h"

#include <cmath>
#include <string>

namespace es {
namespace {

[[noreturn]] void diverged(int64_t update, const std::string& what) {
  throw TrainingDiverged("training diverged at update " + std::to_string(update) + ": " + what +
                         ". Nothing of this state was acted on or written: checkpoints/latest.ckpt, if the run has one "
                         "yet, holds the last finite state. Resume it (--resume RUN_DIR) with smaller learning "
                         "rates (--critic-lr, --actor-lr)");
}

}  // namespace

void check_update_finite(const UpdateStats& s, int64_t update) {
  const struct {
    const char* name;
    float value;
    bool nan_means_skipped;
  } figures[] = {{"critic_loss", s.critic_loss, false},
                 {"q_mean", s.q_mean, false},
                 {"actor_loss", s.actor_loss, true},
                 {"ensemble_std", s.ensemble_std, true}};
  for (const auto& f : figures)
    if (!std::isfinite(f.value) && !(f.nan_means_skipped && std::isnan(f.value)))
      diverged(update, std::string(f.name) + " is " + std::to_string(f.value));
}

Eigen::Map<const Vector> finite_policy_params(const Agent& agent) {
  const auto p = agent.policy_params();
  // 0 x is 0 for every finite x and NaN for NaN and ±inf: one vectorized pass, where allFinite() takes 15x longer.
  if (std::isfinite((p.array() * 0.0f).sum())) return p;
  Eigen::Index i = 0;
  while (std::isfinite(p[i])) ++i;
  diverged(agent.updates(),
           "acting weight " + std::to_string(i) + " of " + std::to_string(p.size()) + " is " + std::to_string(p[i]));
}

}  // namespace es
