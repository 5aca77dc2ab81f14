#include "replay/local_replay.h"

namespace es {

LocalReplay::LocalReplay(int obs_dim, int act_dim, int64_t capacity, uint64_t seed)
    : buffer_(obs_dim, act_dim, capacity), sampler_(seed) {}

bool LocalReplay::next(int batch_size, TransitionBatch* out) {
  if (buffer_.size() < batch_size) return false;
  buffer_.gather(sampler_.sample(buffer_.size(), batch_size), out);
  return true;
}

void LocalReplay::save(BinaryWriter& w) const {
  buffer_.save(w);
  sampler_.save(w);
}

void LocalReplay::load(BinaryReader& r) {
  buffer_.load(r);
  sampler_.load(r);
}

}  // namespace es
