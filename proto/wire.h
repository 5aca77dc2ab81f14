#pragma once
// The edge between es-rl's plain data and the wire schema (es.proto): building and checking handshakes, packing
// transition batches and weights into messages and unpacking them again. Every check that untrusted bytes need
// happens here, once, and a refusal says what was wrong.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/transition.h"
#include "es.pb.h"

namespace es::wire {

// A receiver refuses any frame larger than this before parsing it (a Humanoid batch of 4096 transitions is ~12 MB).
constexpr size_t kMaxMessageBytes = size_t{64} << 20;

// How refused HelloReply reasons that ask a client to say Hello again begin (docs/protocol.md, section 3): the
// replay holds no handshake of this routing id; or another connected actor holds the peer_id, which may be a
// restarted actor's predecessor not yet noticed gone.
constexpr std::string_view kSendHelloFirst = "send Hello first";
constexpr std::string_view kPeerIdInUse = "peer_id in use:";

// The routing id a client sets: its peer_id and its incarnation, so that two processes are never taken for one
// (ZeroMQ would hand one's connection over to the other) while a reconnecting process keeps its own.
std::string routing_id(const Hello& hello);

struct Identity {
  Role role = ROLE_UNSPECIFIED;
  std::string peer_id;
  std::string env_id;
  int obs_dim = 0;
  int act_dim = 0;
  std::string algo;
  uint32_t env_digest = 0;  // env::EnvSpec::digest; 0 for a process without an env of its own
};

Hello make_hello(const Identity& me, uint64_t incarnation);
// A fresh random incarnation for a process start, so its peers can tell a restart from a reconnect.
uint64_t random_incarnation();
// Empty when a peer saying `theirs` may talk to `mine`; otherwise which field differs, with both values.
// Roles are not compared (each server knows which roles it serves).
std::string incompatibility(const Hello& mine, const Hello& theirs);

// Parses one frame into an Envelope; false (with *error set) for an oversized, unparsable or empty message.
bool parse(const void* data, size_t size, Envelope* out, std::string* error);
std::string serialize(const Envelope& envelope);

// TransitionBatch <-> Transitions / SampleReply. The decoders check every length against the dimensions and the
// contents with validate(); they return an empty string on success, otherwise the reason for refusal.
void encode(const TransitionBatch& batch, Transitions* out);
// Adds the batch's transitions after those `out` holds (one message carrying several batches).
void append(const TransitionBatch& batch, Transitions* out);
std::string decode(const Transitions& msg, int obs_dim, int act_dim, TransitionBatch* out);
void encode(const TransitionBatch& batch, SampleReply* out);
std::string decode(const SampleReply& msg, int obs_dim, int act_dim, TransitionBatch* out);

// Flat float32 parameters <-> bytes.
void encode_floats(std::span<const float> values, std::string* out);
// Empty on success; refuses a length that is not expected_count floats, or any non-finite value.
std::string decode_floats(const std::string& bytes, size_t expected_count, std::vector<float>* out);

}  // namespace es::wire
