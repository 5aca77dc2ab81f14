#include "replay/sampler.h"

namespace es {

std::span<const int64_t> UniformSampler::sample(int64_t size, int batch_size) {
  indices_.resize(static_cast<size_t>(batch_size));
  for (auto& i : indices_) i = static_cast<int64_t>(rng_.below(static_cast<uint64_t>(size)));
  return indices_;
}

}  // namespace es
