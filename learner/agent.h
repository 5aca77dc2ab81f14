#pragma once
// The one interface every algorithm implements (TD3 now; SAC, REDQ and the offline ones later), so es-train,
// es-learner and the benchmarks treat them alike.

#include <cmath>
#include <cstdint>
#include <limits>

#include "common/binary_io.h"
#include "common/nn/mlp.h"
#include "common/transition.h"

namespace es {

struct UpdateStats {
  float critic_loss = 0.0f;                                     // summed over the K critics, as TD3 reports it
  float actor_loss = std::numeric_limits<float>::quiet_NaN();  // NaN on updates that skip the actor (policy delay)
  float q_mean = 0.0f;                                          // mean over critics and batch of Q(s, a)
  // Mean over the batch of std_i Q'_i(s', a'); NaN on updates that do not measure it (REDQ between actor updates).
  float ensemble_std = 0.0f;
};

class Agent {
 public:
  virtual ~Agent() = default;
  // One gradient step on a batch. Allocates nothing once the batch size is fixed.
  virtual UpdateStats update(const TransitionBatch& batch) = 0;
  virtual int64_t updates() const = 0;
  // The caller is about to wait (for data) before its next update: threads that share the updates stop spinning
  // for it and block until then.
  virtual void rest() = 0;
  // The updates that moved the acting network (the delayed actor's steps): its weights change with no others.
  virtual int64_t policy_updates() const = 0;
  // The acting network, in the layout a Policy built from policy_spec() accepts.
  virtual const nn::MlpSpec& policy_spec() const = 0;
  virtual Eigen::Map<const Vector> policy_params() const = 0;
  // Networks, targets, optimizer moments and the agent's own Rng: a loaded agent continues bit for bit.
  virtual void save(BinaryWriter& w) const = 0;
  virtual void load(BinaryReader& r) = 0;
};

}  // namespace es
