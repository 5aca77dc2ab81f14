#pragma once
// Why the replay refused a message, and a count per reason (saved in snapshots). Not thread-safe.

#include <array>
#include <cstdint>

#include "common/binary_io.h"

namespace es {

enum class Refusal : int {
  kFraming,       // not exactly one data frame after the routing id
  kOversized,     // over wire::kMaxMessageBytes
  kUnparsable,    // not an Envelope (garbage, truncated) or an Envelope without a body
  kWrongBody,     // an Envelope body this socket does not take
  kNoHello,       // a message from a routing id without an accepted Hello
  kIncompatible,  // a Hello that does not match (protocol, role, env, dims, algo) or a full peer table
  kBadBatch,      // Transitions that do not decode: lengths, dimensions, NaN/Inf, flags not 0/1, count 0
  kOutOfOrder,    // a duplicate or older Transitions sequence
  kWindowFull,    // more unacknowledged Transitions from one actor than the replay holds
  kBadRequest,    // a SampleRequest for 0 or too many transitions
  kQueueFull,     // more queued SampleRequests from one learner than the replay holds
};
constexpr int kRefusalKinds = 11;

// A short snake_case name, as used in logs and docs ("bad_batch").
const char* name(Refusal reason);

struct RefusalCounts {
  uint64_t total = 0;
  std::array<uint64_t, kRefusalKinds> by_reason{};

  void add(Refusal reason) {
    ++total;
    ++by_reason[static_cast<size_t>(reason)];
  }
  uint64_t operator[](Refusal reason) const { return by_reason[static_cast<size_t>(reason)]; }
  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);
};

}  // namespace es
