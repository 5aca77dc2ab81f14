#pragma once
// How a run notices that training diverged (a learning rate too high for the task, say): an update's losses turn
// non-finite, or the acting weights do. Every mode checks each update, and the weights wherever they leave the
// agent (to an actor, an evaluation, a checkpoint), so a diverged state is never acted on or written: the run
// stops with TrainingDiverged, and checkpoints/latest.ckpt keeps the last finite state to resume from.

#include <cstdint>
#include <stdexcept>

#include "learner/agent.h"

namespace es {

class TrainingDiverged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// es-train's and es-learner's exit status for a diverged run, told apart from other failures: es-launch does not
// start such a learner again, since it would diverge again.
inline constexpr int kDivergedExitStatus = 3;

// The exit status for a run that failed with e: kDivergedExitStatus for TrainingDiverged, 1 otherwise.
inline int failure_exit_status(const std::exception& e) {
  return dynamic_cast<const TrainingDiverged*>(&e) ? kDivergedExitStatus : 1;
}

// Throws TrainingDiverged naming the first of the update's figures that is not finite. The NaN that marks an
// update without an actor step (actor_loss) or without a disagreement measured (ensemble_std) passes.
void check_update_finite(const UpdateStats& stats, int64_t update);

// The agent's acting weights, checked finite; throws TrainingDiverged naming the first that is not.
Eigen::Map<const Vector> finite_policy_params(const Agent& agent);

}  // namespace es
