#pragma once
// es-replay's server: a ring buffer behind two ZeroMQ ROUTER sockets, one for actors (Hello, then Transitions,
// each acknowledged once stored) and one for learners (Hello, then pipelined SampleRequests, answered in order
// when the rate limiter allows, and RunFinished at the end of a run: from then on inserts are stored unheld and
// every reply to an actor tells it to stop). docs/protocol.md is the contract. Everything runs on the thread that
// calls run(); only stats() may be called from other threads. Every queue is bounded, and malformed input is
// refused, counted and answered where the peer is known, never fatal.

#include <spdlog/logger.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <zmq.hpp>

#include "proto/zmq_io.h"
#include "replay/background_snapshot.h"
#include "replay/journal.h"
#include "replay/replay_state.h"
#include "replay/sampler.h"
#include "replay/throttled_log.h"

namespace es {

struct ReplayServerConfig {
  std::string actor_bind = "tcp://*:5555";
  std::string learner_bind = "tcp://*:5556";
  ReplayShape shape;           // env, dimensions, capacity and rate limiter
  std::string algo;            // compared at the handshake; empty accepts any
  uint64_t seed = 0;           // of the sampler
  std::string snapshot_path;   // empty: no snapshots
  double snapshot_every_s = 300;  // 0: no periodic snapshots; periodic ones are written in the background
  bool restore = false;  // start from the snapshot at snapshot_path and the journal after it (either must exist)
  // With a snapshot path: every stored batch is appended to the journal, <snapshot_path>.journal.<n>, before its
  // ack, so that a replay that dies loses nothing it acknowledged (replay/journal.h).
  bool journal = true;
  bool accept_env_change = false;  // restore a snapshot whose env digest differs from shape.env_digest (warning)
  int max_unacked = 64;        // held batches per actor; a larger actor window is refused (window_full)
  int max_queued = 64;         // queued SampleRequests per learner (queue_full beyond)
  size_t max_held_bytes = size_t{256} << 20;  // held inserts in all; above it the actor socket is not read
};

// A consistent copy of the server's counters.
struct ReplayServerStats {
  int64_t size = 0;
  int64_t capacity = 0;
  int64_t inserted = 0;
  uint64_t sampled = 0;
  RefusalCounts refusals;
  double insert_wait_s = 0;
  double sample_wait_s = 0;
  uint64_t lost_batches = 0;
  size_t actors = 0;           // in the table (accepted or restored)
  size_t learners = 0;
  size_t held_inserts = 0;
  size_t queued_requests = 0;
  uint64_t snapshots = 0;         // written by this process
  uint64_t failed_snapshots = 0;  // periodic ones that failed (logged; the previous file stays whole)
  uint64_t journal_failures = 0;  // failed journal writes (logged; the journal then waits for the next snapshot)
  double last_snapshot_s = 0;     // how long the last one took
  bool snapshot_running = false;  // a periodic one is being written in the background
  bool run_finished = false;      // a learner said RunFinished, and no learner of another incarnation said Hello since
};

class ReplayServer {
 public:
  // Binds both sockets; with config.restore, first loads the snapshot (throwing, before binding, if it is
  // missing or refused). Throws std::invalid_argument on a bad config and std::runtime_error when a bind fails.
  ReplayServer(ReplayServerConfig config, std::shared_ptr<spdlog::logger> log);

  // Serves until stop is set (checked every kPollInterval), writing periodic snapshots if configured.
  void run(const std::atomic<bool>& stop);
  // Writes config.snapshot_path now, on this thread (a no-op without one), after stopping a background one still
  // being written: the final snapshot. Not while run() is running on another thread.
  void snapshot();

  ReplayServerStats stats() const;  // any thread; as of the end of the loop's last iteration
  // The bound endpoints, resolved (a "tcp://127.0.0.1:*" bind reports the port it got).
  const std::string& actor_endpoint() const { return actor_endpoint_; }
  const std::string& learner_endpoint() const { return learner_endpoint_; }

  static constexpr std::chrono::milliseconds kPollInterval{20};

 private:
  struct HeldInsert {
    std::string routing_id;
    uint64_t incarnation;
    wire::Transitions meta;  // without its float arrays, which are decoded into batch
    TransitionBatch batch;
    size_t bytes;
  };
  struct LearnerRecord {
    std::string peer_id;
    uint64_t incarnation = 0;
    int queued = 0;
    std::chrono::steady_clock::time_point last_seen;
  };
  struct QueuedRequest {
    std::string routing_id;
    uint64_t incarnation;
    uint64_t request_id;
    int batch_size;
  };

  // A ROUTER socket, and whether it may hold messages not yet read (run() says why that is tracked).
  struct Side {
    explicit Side(zmq::context_t& context) : socket(context, zmq::socket_type::router) {}
    zmq::socket_t socket;
    bool unread = true;
  };

  // Reads up to kBurst messages; returns whether the socket may still hold more.
  bool read_burst(Side& side, std::chrono::steady_clock::time_point now);
  void on_actor_message(wire::Received& msg, std::chrono::steady_clock::time_point now);
  void on_transitions(const std::string& routing_id, ActorRecord& actor, wire::Transitions& msg);
  void on_learner_message(wire::Received& msg, std::chrono::steady_clock::time_point now);
  void on_sample_request(const std::string& routing_id, LearnerRecord& learner, const wire::SampleRequest& req);
  void on_run_finished(const std::string& routing_id, LearnerRecord& learner, const wire::RunFinished& done);
  // Checks a Hello for this socket's role; empty when it may connect.
  std::string check_hello(const wire::Hello& hello, wire::Role role) const;
  // Empty unless another connected actor holds peer_id (then the refusal's reason).
  std::string check_peer_id_free(const std::string& peer_id, const std::string& rid);
  bool connected(Side& side, const std::string& rid);
  // Forgets the departed learners of peer_id; empty unless a connected one holds it still (then the reason).
  std::string check_learner_free(const std::string& peer_id, const std::string& rid);
  void reply_hello(Side& side, const std::string& routing_id, const std::string& reason);
  // An accepted HelloReply's account of what this routing id is still owed.
  void fill_owed(const Side& side, const std::string& routing_id, wire::HelloReply* reply);
  // Sends without blocking (a peer whose queue is full loses the message, as ROUTER sockets do).
  void send(Side& side, const std::string& routing_id, const wire::Envelope& envelope);

  // Stores what the limiter allows and serves what it allows, alternately, until neither can move.
  void make_progress(std::chrono::steady_clock::time_point now);
  // Whether an insert may land now: the limiter allows it, or the run is finished (no learner will sample).
  bool may_insert() const;
  bool run_finished() const { return state_.finished_by.has_value(); }
  void store(const std::string& routing_id, ActorRecord& actor, const wire::Transitions& meta,
             const TransitionBatch& batch, bool held);
  void serve(const QueuedRequest& request, std::chrono::steady_clock::time_point now);
  void fill_stats(wire::ReplayStats* stats, std::chrono::steady_clock::time_point now);
  void periodic(std::chrono::steady_clock::time_point now);
  // Periodic, or owed at the run's end; written by a forked child (replay/background_snapshot.h).
  void start_background_snapshot();
  SnapshotOutcome write_snapshot_here();  // on this thread; the error, if any, in the outcome
  // Counts and logs a snapshot's outcome; once one is written, the journal segments up to `covered` go.
  void record_snapshot(const SnapshotOutcome& outcome, uint64_t covered);
  // Starts the journal's next segment where a snapshot is taken; returns the last one the snapshot holds.
  uint64_t rotate_journal();
  void journal_failed(const std::string& error);
  void publish_stats(std::chrono::steady_clock::time_point now);

  // Counts and logs (throttled) a refusal; the caller answers it where the peer is known.
  void refuse(Refusal reason, const char* socket, const std::string& routing_id, const std::string& detail);
  void ack(const std::string& routing_id, uint64_t sequence, const std::string& error, bool held = false);
  void refuse_request(const std::string& routing_id, uint64_t request_id, const std::string& error);

  ReplayServerConfig config_;
  std::shared_ptr<spdlog::logger> log_;
  ThrottledLog warnings_;
  ReplayState state_;
  UniformSampler sampler_;
  wire::Hello mine_;
  int64_t max_batch_;  // the largest SampleRequest served: the limiter's window and the message size limit

  zmq::context_t context_{1};
  Side actor_side_, learner_side_;
  std::string actor_endpoint_, learner_endpoint_;

  std::map<std::string, LearnerRecord> learners_;
  std::deque<HeldInsert> held_;
  size_t held_bytes_ = 0;
  std::deque<QueuedRequest> requests_;
  std::optional<std::chrono::steady_clock::time_point> inserts_held_since_, requests_held_since_;

  // Reused across messages, so the steady state allocates little.
  TransitionBatch decoded_, sampled_;
  wire::Envelope ack_, sample_reply_;

  std::chrono::steady_clock::time_point next_snapshot_, next_tick_, next_status_;
  BackgroundSnapshot background_;
  uint64_t background_covers_ = 0;  // the last journal segment the background snapshot holds
  bool snapshot_owed_ = false;      // the run finished: a snapshot goes as soon as none is being written
  std::unique_ptr<JournalWriter> journal_;
  uint64_t snapshots_ = 0, failed_snapshots_ = 0, journal_failures_ = 0;
  double last_snapshot_s_ = 0;

  mutable std::mutex stats_mutex_;
  ReplayServerStats published_;
};

}  // namespace es
