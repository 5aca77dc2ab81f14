#pragma once
// A small, portable PRNG (xoshiro256**, seeded by splitmix64) with its own uniform and normal draws, so a seed
// gives the same stream on every compiler and standard library (std::normal_distribution does not).

#include <cstdint>

#include "common/binary_io.h"

namespace es {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0);

  uint64_t next_u64();
  // Uniform in [0, 1) with 24 bits (float) or 53 bits (double).
  float uniform_float();
  double uniform_double();
  double uniform(double low, double high) { return low + (high - low) * uniform_double(); }
  // Standard normal by the Box–Muller transform; caches the second draw.
  double normal();
  // Uniform integer in [0, n), unbiased (Lemire's method).
  uint64_t below(uint64_t n);

  // An independent stream derived from this seed and a stream index (e.g. per actor, per eval env).
  static Rng derive(uint64_t seed, uint64_t stream);

  // The full state, for checkpoints: a restored Rng continues the same stream.
  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  uint64_t s_[4];
  double cached_normal_ = 0.0;
  bool has_cached_normal_ = false;
};

}  // namespace es
