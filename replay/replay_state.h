#pragma once
// Everything es-replay keeps across a restart, as one value: the stored transitions, the rate limiter's counters,
// what it knows of each actor and its running totals. A snapshot (replay/snapshot.h) is exactly this, so the
// server's other state (sockets, handshakes, held inserts, queued requests) is by construction never saved.

#include <cstdint>
#include <optional>
#include <string>

#include "replay/actor_table.h"
#include "replay/rate_limiter.h"
#include "replay/refusals.h"
#include "replay/ring_buffer.h"

namespace es {

// What a state is made for: a snapshot of another shape is refused.
struct ReplayShape {
  std::string env_id;
  int obs_dim = 0;
  int act_dim = 0;
  uint32_t env_digest = 0;  // env::EnvSpec::digest of the env the transitions come from; 0: unknown
  int64_t capacity = 0;
  RateLimiterConfig limiter;
};

struct ReplayState {
  explicit ReplayState(const ReplayShape& shape)
      : env_id(shape.env_id),
        env_digest(shape.env_digest),
        buffer(shape.obs_dim, shape.act_dim, shape.capacity),
        limiter(shape.limiter) {}

  std::string env_id;
  uint32_t env_digest;  // of the env that made the transitions (a snapshot of version 1 says 0: unknown)
  RingBuffer buffer;  // inserted = buffer.total_added()
  RateLimiter limiter;
  ActorTable actors;
  RefusalCounts refusals;
  uint64_t sampled = 0;        // transitions ever sampled
  double insert_wait_s = 0;    // wall-clock seconds during which at least one insert was held by the limiter
  double sample_wait_s = 0;    // wall-clock seconds during which at least one sample request was held
  // The incarnation of the learner that said RunFinished, until a learner of another one says Hello (a resumed
  // run). Kept across a restart, so that a replay restored after the end still tells its actors to stop.
  std::optional<uint64_t> finished_by;
};

// Books a batch as stored: into the buffer, the limiter's count and the actor's record (whether it arrives now or
// is read back from the journal).
inline void store_batch(ReplayState& state, ActorRecord& actor, const wire::Transitions& meta,
                        const TransitionBatch& batch) {
  state.buffer.add(batch);
  state.limiter.inserted(batch.size());
  ActorTable::stored(actor, meta);
}

}  // namespace es
