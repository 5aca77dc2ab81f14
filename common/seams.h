#pragma once
// The three seams between actor, replay and learner. Each has an in-process implementation (es-train, the
// single-process mode) and a ZeroMQ one (es-actor / es-replay / es-learner); the code on either side of a seam
// never knows which it talks to.

#include <cstdint>
#include <optional>
#include <vector>

#include "common/transition.h"

namespace es {

// Where an actor puts the transitions it generates.
class TransitionSink {
 public:
  virtual ~TransitionSink() = default;
  virtual void add(const TransitionBatch& batch) = 0;
};

// Where the learner gets training batches from.
class BatchSource {
 public:
  virtual ~BatchSource() = default;
  // Fills *out with batch_size sampled transitions; false when none can be had now (e.g. the rate limiter or a
  // too-small buffer holds sampling back). Never blocks forever.
  virtual bool next(int batch_size, TransitionBatch* out) = 0;
};

// Where an actor gets policy weights from. Versions increase, but start over where the learner restarts from
// its checkpoint; 0 means "no weights yet".
class PolicySource {
 public:
  virtual ~PolicySource() = default;
  // If a version newer than have_version exists (or a restarted learner's), copies its flat parameters into *params
  // and returns it.
  virtual std::optional<uint64_t> latest(uint64_t have_version, std::vector<float>* params) = 0;
};

}  // namespace es
