#pragma once
// An actor's TransitionSink over ZeroMQ: add() hands batches to es-replay in Transitions messages, which it
// answers with an InsertAck once the message is stored. At most `window` batches are unacknowledged, whether they
// went one per message or packed; add() blocks while the window is full — the backpressure of a slow or
// rate-limited replay — and counts that time (ack_wait_s). While the replay's rate limiter holds this actor's
// messages (their acks say `held`), the window is one batch, so each batch goes at once in a message of its own:
// the learner sets the pace then, and anything more would only wait at the replay, as weight lag. Every ack that
// comes back unheld widens it by one again, up to `window`. While it is whole, batches are packed into messages of
// up to max_transitions_per_message (and `window` batches): each message costs the actor a wake-up of ZeroMQ's I/O
// thread (15 µs measured on a KVM guest), and an actor running free gains from paying it less often. A message
// carries one policy version, so a new version starts a new message; drain() sends what is packed.
//
// Sequence numbers run 1, 2, 3… per message for the life of the process, across replay restarts, so the replay
// counts the messages it never received. When the replay restarts, the unacknowledged messages are written off as
// lost and the actor carries on; while it is away, add() blocks and the connection keeps saying Hello. Each
// message carries the actor's step count and the episodes that ended inside it, summed from its own rewards and
// flags (ActorLoop reports an episode's end only after the batch holding its last step may have gone). Not
// thread-safe.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "actor/replay_connection.h"
#include "common/seams.h"

namespace es {

struct ReplaySinkOptions {
  int window = 32;  // unacknowledged batches in flight, at most (es-actor's --window)
  // While the window is whole, batches are packed into one message while the next still fits (es-actor's
  // --max-transitions-per-message).
  int max_transitions_per_message = 64;
  int envs = 1;     // the actor's envs, whose transitions come round-robin (ActorLoop): episodes are summed per env
  // Once stop turns true, add() and drain() keep waiting this long for room and acks, so that an actor stopped
  // by a signal still hands over its last batches (es-actor's --drain-timeout).
  double stop_grace_s = 0;
  ReplayConnectionOptions connection;
};

struct ReplaySinkCounters {
  int64_t sent = 0;      // messages
  int64_t acked = 0;     // messages the replay stored (or answered, the ack lost with its connection)
  int64_t refused = 0;   // messages the replay acknowledged with an error
  int64_t lost = 0;      // messages in flight when the replay restarted, or that never reached it
  int64_t dropped = 0;   // messages given up unsent because the actor was stopping
  int64_t unconfirmed = 0;  // messages still unacknowledged when drain() gave up: the replay may not hold them
  int64_t transitions_acked = 0;
  double ack_wait_s = 0;  // time add() spent blocked on a full window or an absent replay
};

class ReplaySink final : public TransitionSink {
 public:
  // stop: stop_grace_s after it turns true, add() and drain() give up waiting and return.
  ReplaySink(zmq::context_t& context, std::string endpoint, const wire::Identity& me, ReplaySinkOptions options,
             std::shared_ptr<spdlog::logger> log, const std::atomic<bool>& stop);

  // Blocks until the replay accepts this actor (or stop), saying every so often that it still waits. Throws
  // std::runtime_error when the replay refuses it, or when timeout_s > 0 passes with no replay answering.
  void connect(double timeout_s = 0);
  // Packs the batch, or sends it (with what is packed), first waiting for room in the window. Throws like
  // connect().
  void add(const TransitionBatch& batch) override;
  // Blocks while one more batch could not go at once (a full window, or no replay), until stop: a loop that
  // calls it before acting acts with the newest weights, not with those of a batch that would wait to be sent.
  void wait_for_room();
  // Sends what is packed, then waits for the acknowledgements still owed: for timeout_s at most, a replay that is
  // gone included (at shutdown; once stopped, within the grace too). What is still owed then counts as
  // unconfirmed.
  void drain(double timeout_s);

  // The version of the weights acting from now on (0: random actions), reported with each batch.
  void set_policy_version(uint64_t version) { policy_version_ = version; }
  const ReplaySinkCounters& counters() const { return counters_; }
  // Batches sent and not yet acknowledged.
  int in_flight() const { return in_flight_batches_; }
  // Transitions packed into the next message, not yet sent.
  int64_t packed() const { return packed_batches_ > 0 ? message_.transitions().count() : 0; }
  // The window in force: options.window, or less after acks that the limiter held.
  int window() const { return window_; }
  // The replay said a learner finished the run (in an ack or a HelloReply): the actor should stop, and drain()
  // will not wait on the limiter.
  bool run_finished() const { return run_finished_ || connection_.run_finished(); }

 private:
  // Handles at most one message arriving within timeout_s; false when none came.
  bool pump(double timeout_s);
  void on_ack(const wire::InsertAck& ack);
  // After a Hello answered by the same replay: drops what it no longer owes (the acks lost with a connection).
  void reconcile(const wire::HelloReply& reply);
  void add_episodes(const TransitionBatch& batch, wire::Transitions* msg);
  // Sends the packed message, first waiting for room in the window.
  void send_packed();
  // Waits while a message of `batches` more could not go, until stop (within_grace: until stopping()); false when
  // it gave up.
  bool await_room(int batches, bool within_grace);
  // True once stop has been true for stop_grace_s, or drain()'s time is up.
  bool stopping();

  ReplayConnection connection_;
  ReplaySinkOptions options_;
  std::shared_ptr<spdlog::logger> log_;
  const std::atomic<bool>& stop_;
  std::optional<std::chrono::steady_clock::time_point> stopped_at_;  // when stop was first seen true
  std::optional<std::chrono::steady_clock::time_point> drain_until_;  // while drain() runs

  struct InFlight {
    uint64_t sequence;
    int64_t transitions;
    int batches;
  };
  std::deque<InFlight> in_flight_;  // messages, in sequence order
  int in_flight_batches_ = 0;
  int window_;
  bool run_finished_ = false;
  uint64_t next_sequence_ = 1;
  uint64_t policy_version_ = 0;
  int packed_batches_ = 0;  // batches in message_ waiting to be sent
  int64_t env_steps_ = 0;
  struct OpenEpisode {
    double episode_return = 0;
    int64_t length = 0;
  };
  std::vector<OpenEpisode> open_;  // per env: the episode running at the end of the last batch
  int64_t transitions_seen_ = 0;   // so transition t is env t mod envs's
  ReplaySinkCounters counters_;
  wire::Envelope message_, reply_;  // reused, so their buffers are allocated once
};

}  // namespace es
