#pragma once
// The in-process replay used by es-train: a ring buffer with a uniform sampler behind the TransitionSink and
// BatchSource seams. Sampling draws from its own seeded Rng, so a run is reproducible for a seed.

#include "common/rng.h"
#include "common/seams.h"
#include "replay/ring_buffer.h"
#include "replay/sampler.h"

namespace es {

class LocalReplay final : public TransitionSink, public BatchSource {
 public:
  LocalReplay(int obs_dim, int act_dim, int64_t capacity, uint64_t seed);

  void add(const TransitionBatch& batch) override { buffer_.add(batch); }
  // False until the buffer holds at least batch_size transitions.
  bool next(int batch_size, TransitionBatch* out) override;

  const RingBuffer& buffer() const { return buffer_; }
  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  RingBuffer buffer_;
  UniformSampler sampler_;
};

}  // namespace es
