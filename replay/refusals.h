#pragma once
// Why the replay refused a message, and the bookkeeping of refusals: a count per reason (saved in snapshots) and a
// rate-limited log, so a peer flooding garbage is reported without flooding the log. Neither is thread-safe.

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include <spdlog/logger.h>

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

class RefusalLog {
 public:
  // At most burst warnings per reason per window are logged; the rest are counted and summarised later.
  explicit RefusalLog(std::shared_ptr<spdlog::logger> log, int burst = 5,
                      std::chrono::steady_clock::duration window = std::chrono::seconds(10));

  // Logs one refusal (unless suppressed) with the socket, peer and reason.
  void log(Refusal reason, const char* socket, const std::string& peer, const std::string& detail);
  // Logs the summary of any window that has ended with suppressed refusals; call it now and then, so the
  // summary of a flood that stopped is not left unsaid.
  void tick();

 private:
  struct Window {
    std::chrono::steady_clock::time_point start;
    int logged = 0;
    uint64_t suppressed = 0;
  };
  void roll(size_t reason, std::chrono::steady_clock::time_point now);

  std::shared_ptr<spdlog::logger> log_;
  int burst_;
  std::chrono::steady_clock::duration window_;
  std::array<Window, kRefusalKinds> windows_{};
};

// Peer ids and routing ids come from the network: printable ASCII is shown as is, anything else as \xNN,
// cut to a sane length, so a hostile id cannot garble the log.
std::string printable(const std::string& id);

}  // namespace es
