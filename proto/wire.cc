#include "proto/wire.h"

#include <cmath>
#include <cstring>
#include <random>
#include <sstream>
#include <type_traits>

#include "common/env_digest.h"

namespace es::wire {
namespace {

static_assert(sizeof(float) == 4, "the wire carries IEEE-754 float32");

void append_floats(const Matrix& m, std::string* out) {
  out->append(reinterpret_cast<const char*>(m.data()), sizeof(float) * static_cast<size_t>(m.size()));
}

void append_flags(const Matrix& m, std::string* out) {
  const size_t at = out->size();
  out->resize(at + static_cast<size_t>(m.size()));
  for (Eigen::Index i = 0; i < m.size(); ++i) (*out)[at + static_cast<size_t>(i)] = m(i) != 0.0f ? 1 : 0;
}

// Copies a float field into m (rows x count); empty on success.
std::string get_floats(const std::string& bytes, const char* field, Eigen::Index rows, Eigen::Index count,
                       Matrix* m) {
  const size_t expected = sizeof(float) * static_cast<size_t>(rows * count);
  if (bytes.size() != expected)
    return std::string(field) + " has " + std::to_string(bytes.size()) + " bytes, expected " +
           std::to_string(expected) + " (" + std::to_string(count) + " x " + std::to_string(rows) + " float32)";
  m->resize(rows, count);
  std::memcpy(m->data(), bytes.data(), expected);
  return {};
}

std::string get_flags(const std::string& bytes, const char* field, Eigen::Index count, Matrix* m) {
  if (bytes.size() != static_cast<size_t>(count))
    return std::string(field) + " has " + std::to_string(bytes.size()) + " bytes, expected " + std::to_string(count);
  m->resize(1, count);
  for (Eigen::Index i = 0; i < count; ++i) {
    const auto b = static_cast<unsigned char>(bytes[static_cast<size_t>(i)]);
    if (b > 1) return std::string(field) + "[" + std::to_string(i) + "] = " + std::to_string(b) + " is not 0 or 1";
    (*m)(i) = static_cast<float>(b);
  }
  return {};
}

template <typename Message>
std::string decode_common(const Message& msg, int obs_dim, int act_dim, TransitionBatch* out) {
  const Eigen::Index n = msg.count();
  if (n == 0) return "empty batch (count 0)";
  std::string e;
  if (!(e = get_floats(msg.obs(), "obs", obs_dim, n, &out->obs)).empty() ||
      !(e = get_floats(msg.action(), "action", act_dim, n, &out->action)).empty() ||
      !(e = get_floats(msg.reward(), "reward", 1, n, &out->reward)).empty() ||
      !(e = get_floats(msg.next_obs(), "next_obs", obs_dim, n, &out->next_obs)).empty() ||
      !(e = get_flags(msg.terminated(), "terminated", n, &out->terminated)).empty())
    return e;
  if constexpr (std::is_same_v<Message, Transitions>) {  // samples drop truncated: the learner never reads it
    if (!(e = get_flags(msg.truncated(), "truncated", n, &out->truncated)).empty()) return e;
  } else {
    out->truncated.setZero(1, n);
  }
  return validate(*out, obs_dim, act_dim);
}

// Columns are transitions, so appending each field's bytes appends the batch's transitions.
template <typename Message>
void append_common(const TransitionBatch& b, Message* out) {
  out->set_count(out->count() + static_cast<uint32_t>(b.size()));
  append_floats(b.obs, out->mutable_obs());
  append_floats(b.action, out->mutable_action());
  append_floats(b.reward, out->mutable_reward());
  append_floats(b.next_obs, out->mutable_next_obs());
  append_flags(b.terminated, out->mutable_terminated());
}

// Empties the transitions but keeps the fields' buffers, so a reused message allocates once.
template <typename Message>
void clear_common(Message* out) {
  out->set_count(0);
  out->mutable_obs()->clear();
  out->mutable_action()->clear();
  out->mutable_reward()->clear();
  out->mutable_next_obs()->clear();
  out->mutable_terminated()->clear();
}

}  // namespace

Hello make_hello(const Identity& me, uint64_t incarnation) {
  Hello h;
  h.set_protocol_version(PROTOCOL_VERSION);
  h.set_role(me.role);
  h.set_peer_id(me.peer_id);
  h.set_incarnation(incarnation);
  h.set_env_id(me.env_id);
  h.set_obs_dim(static_cast<uint32_t>(me.obs_dim));
  h.set_act_dim(static_cast<uint32_t>(me.act_dim));
  h.set_algo(me.algo);
  h.set_env_digest(me.env_digest);
  return h;
}

uint64_t random_incarnation() {
  std::random_device rd;
  return (uint64_t{rd()} << 32) ^ rd();
}

std::string routing_id(const Hello& hello) {
  // ZeroMQ takes at most 255 bytes; the incarnation's 17 are what keeps it unique.
  std::ostringstream os;
  os << hello.peer_id().substr(0, 238) << '/' << std::hex << hello.incarnation();
  return os.str();
}

std::string incompatibility(const Hello& mine, const Hello& theirs) {
  auto differs = [](const char* field, const auto& a, const auto& b) {
    std::ostringstream os;
    os << field << " differs: peer has '" << b << "', this process has '" << a << "'";
    return os.str();
  };
  if (theirs.protocol_version() != mine.protocol_version())
    return differs("protocol version", mine.protocol_version(), theirs.protocol_version());
  if (theirs.env_id() != mine.env_id()) return differs("env", mine.env_id(), theirs.env_id());
  if (theirs.obs_dim() != mine.obs_dim()) return differs("obs_dim", mine.obs_dim(), theirs.obs_dim());
  if (theirs.act_dim() != mine.act_dim()) return differs("act_dim", mine.act_dim(), theirs.act_dim());
  if (digests_differ(mine.env_digest(), theirs.env_digest()))
    return differs("env digest", digest_hex(mine.env_digest()), digest_hex(theirs.env_digest())) + " (" +
           std::string(kEnvChangeCauses) + ")";
  if (!mine.algo().empty() && !theirs.algo().empty() && theirs.algo() != mine.algo())
    return differs("algo", mine.algo(), theirs.algo());
  return {};
}

bool parse(const void* data, size_t size, Envelope* out, std::string* error) {
  if (size > kMaxMessageBytes) {
    *error = "message of " + std::to_string(size) + " bytes exceeds the " + std::to_string(kMaxMessageBytes) +
             "-byte limit";
    return false;
  }
  if (!out->ParseFromArray(data, static_cast<int>(size))) {
    *error = "not a valid Envelope (" + std::to_string(size) + " bytes of garbage or a truncated message)";
    return false;
  }
  if (out->body_case() == Envelope::BODY_NOT_SET) {
    *error = "Envelope without a body (" + std::to_string(size) + " bytes)";
    return false;
  }
  return true;
}

std::string serialize(const Envelope& envelope) { return envelope.SerializeAsString(); }

void encode(const TransitionBatch& batch, Transitions* out) {
  clear_common(out);
  out->mutable_truncated()->clear();
  append(batch, out);
}

void append(const TransitionBatch& batch, Transitions* out) {
  append_common(batch, out);
  append_flags(batch.truncated, out->mutable_truncated());
}

std::string decode(const Transitions& msg, int obs_dim, int act_dim, TransitionBatch* out) {
  return decode_common(msg, obs_dim, act_dim, out);
}

void encode(const TransitionBatch& batch, SampleReply* out) {
  clear_common(out);
  append_common(batch, out);
}

std::string decode(const SampleReply& msg, int obs_dim, int act_dim, TransitionBatch* out) {
  return decode_common(msg, obs_dim, act_dim, out);
}

void encode_floats(std::span<const float> values, std::string* out) {
  out->assign(reinterpret_cast<const char*>(values.data()), sizeof(float) * values.size());
}

std::string decode_floats(const std::string& bytes, size_t expected_count, std::vector<float>* out) {
  if (bytes.size() != sizeof(float) * expected_count)
    return "params has " + std::to_string(bytes.size()) + " bytes, expected " + std::to_string(expected_count) +
           " float32";
  out->resize(expected_count);
  std::memcpy(out->data(), bytes.data(), bytes.size());
  for (size_t i = 0; i < expected_count; ++i)
    if (!std::isfinite((*out)[i])) return "params[" + std::to_string(i) + "] is not finite";
  return {};
}

}  // namespace es::wire
