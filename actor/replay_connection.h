#pragma once
// One DEALER connection to es-replay with the handshake its two kinds of client share (actors through
// ReplaySink, the learner through ReplaySource).
//
// It says Hello until the replay accepts it, and says it again when the replay answers "send Hello first" (it
// restarted and forgot this peer) or falls silent for silence_s while the owner awaits a reply (it may be gone;
// ZeroMQ reconnects the TCP connection by itself, so the Hello gets through once a replay listens again). When a
// Hello is accepted, receive() reports whether the session is fresh — a replay that forgot this peer, or one of
// another incarnation — so that the owner writes off what it had in flight, or resumed: the same replay, which
// still owes its replies. Messages are queued only on a live connection (ZMQ_IMMEDIATE), so nothing queued for a
// dead replay reaches its successor. A Hello refused because another connected actor holds the peer_id is said
// again until that one is gone (a warning every 30 s); any other refused Hello (a mismatch) throws. Not
// thread-safe.

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include <spdlog/logger.h>
#include <zmq.hpp>

#include "proto/wire.h"

namespace es {

struct ReplayConnectionOptions {
  double silence_s = 5.0;      // a replay silent this long while a reply is awaited is presumed gone
  double hello_every_s = 0.5;  // how often an unanswered Hello is said again
};

class ReplayConnection {
 public:
  // Connects a DEALER whose routing id is wire::routing_id: the peer_id and this process's incarnation.
  ReplayConnection(zmq::context_t& context, std::string endpoint, const wire::Identity& me,
                   ReplayConnectionOptions options, std::shared_ptr<spdlog::logger> log);

  enum class Event {
    kNothing,         // nothing arrived in time, or only the handshake's own traffic
    kMessage,         // *out holds a message of the session (InsertAck, SampleReply)
    kFreshSession,    // a Hello was accepted by a replay that holds nothing of this peer's earlier messages
    kResumedSession,  // a Hello was accepted by the same replay, which still owes its replies
  };
  // Waits up to timeout_s for one message from the replay. awaiting: whether the owner expects replies now (only
  // then does silence mean trouble). Throws std::runtime_error, naming the reason, when the replay refuses Hello.
  Event receive(double timeout_s, bool awaiting, wire::Envelope* out);
  bool in_session() const { return state_ == State::kSession; }
  // An accepted HelloReply said the run is finished (a learner said RunFinished).
  bool run_finished() const { return run_finished_; }
  // The HelloReply that began the session: after kResumedSession, what the replay still owes (last_sequence,
  // unanswered), so the owner writes off what it awaits in vain.
  const wire::HelloReply& session_reply() const { return session_reply_; }
  // Sends a message of the session without blocking; false (and a new handshake) when the replay is unreachable.
  bool send(const wire::Envelope& envelope);

  const std::string& endpoint() const { return endpoint_; }

 private:
  using Clock = std::chrono::steady_clock;
  enum class State { kHandshake, kSession };

  void begin_handshake(bool forgotten);
  void say_hello();
  Event on_hello_reply(const wire::HelloReply& reply);

  zmq::socket_t socket_;
  std::string endpoint_;
  wire::Envelope hello_;
  ReplayConnectionOptions options_;
  std::shared_ptr<spdlog::logger> log_;

  State state_ = State::kHandshake;
  bool forgotten_ = true;  // the replay holds nothing of ours (true before the first session)
  std::optional<uint64_t> replay_incarnation_;
  Clock::time_point next_hello_{};
  Clock::time_point last_activity_;  // the newest message sent or received
  bool run_finished_ = false;
  wire::HelloReply session_reply_;
  bool holding_ = false;  // a silence ended with the same replay answering: it holds us back, so probe quietly
  Clock::time_point next_in_use_warning_{};
};

}  // namespace es
