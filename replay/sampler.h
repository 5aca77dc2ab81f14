#pragma once
// Uniform sampling with replacement over the stored transitions (TD3/SAC's ReplayBuffer.sample). The index buffer
// is reused, so sampling a constant batch size allocates nothing.

#include <cstdint>
#include <span>
#include <vector>

#include "common/rng.h"

namespace es {

class UniformSampler {
 public:
  explicit UniformSampler(uint64_t seed) : rng_(seed) {}
  // batch_size indices in [0, size); valid until the next call.
  std::span<const int64_t> sample(int64_t size, int batch_size);
  void save(BinaryWriter& w) const { rng_.save(w); }
  void load(BinaryReader& r) { rng_.load(r); }

 private:
  Rng rng_;
  std::vector<int64_t> indices_;
};

}  // namespace es
