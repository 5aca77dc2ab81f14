#pragma once
// The learner's BatchSource over ZeroMQ: SampleRequests to es-replay, `prefetch` of them in flight, so the
// learner never waits a round trip per batch — while it updates on one batch, the next ones are being sampled
// and sent. Each request may ask for several batches at once, handed out one per next(): each message costs the
// replay and both ZeroMQ I/O threads far more than its bytes. Every reply carries the replay's counters
// (ReplayStats); the newest are kept, and the finished episodes they report (each once) are collected for the
// learner.
//
// When the replay restarts, the requests it held are written off and as many are issued again; when it was only
// slow (the same replay answers the Hello) they stay in flight. While it is away next() returns false after
// waiting at most wait_s, so the learner's loop keeps running. Request ids are never reused, so no reply is
// mistaken for another's. A refused request means this learner and the replay disagree (the batch size, the
// prefetch): it throws. Not thread-safe.

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <vector>

#include "actor/replay_connection.h"
#include "common/seams.h"

namespace es {

struct ReplaySourceOptions {
  int prefetch = 1;  // sample requests in flight
  // Batches per request, at most as many as the replay's largest sample holds (HelloReply.max_sample_batch). The
  // defaults keep as many batches on their way as 4 requests of one did, at a quarter of the messages: under
  // es-launch on 2 cores that made the learner 6-10 % faster.
  int batches_per_request = 4;
  double wait_s = 0.1;  // the longest one next() call waits
  // The replay's samples per insert this learner's flags ask for (--batch-size x --utd); a replay that says
  // otherwise at the handshake is warned of, with the updates per env step it makes. 0: not compared.
  double samples_per_insert = 0;
  // Called when next() has no batch at hand and is about to wait for one (es-learner rests its update threads).
  std::function<void()> before_wait;
  ReplayConnectionOptions connection;
};

class ReplaySource final : public BatchSource {
 public:
  ReplaySource(zmq::context_t& context, std::string endpoint, const wire::Identity& me, ReplaySourceOptions options,
               std::shared_ptr<spdlog::logger> log);

  // Waits up to wait_s for a batch of batch_size (the same on every call). Throws std::runtime_error when the
  // replay refuses this learner or a request.
  bool next(int batch_size, TransitionBatch* out) override;

  // The replay's counters from the newest reply; has_stats() is false before the first.
  bool has_stats() const { return has_stats_; }
  const wire::ReplayStats& stats() const { return stats_; }
  // Moves the episodes reported since the last call into *out (appending).
  void take_episodes(std::vector<wire::EpisodeStat>* out);
  // Time next() spent waiting for replies, in all: the learner's idle time.
  double wait_s() const { return wait_s_; }
  // Tells the replay the run is finished (RunFinished), so it stops holding its actors, and waits up to timeout_s
  // for its answer; false (logged) when none came, or the replay does not take the message. No next() after it.
  bool finish(const wire::RunFinished& done, double timeout_s);

 private:
  void top_up(int batch_size);
  // Copies the next batch of the last reply into *out.
  void take_pending(int batch_size, TransitionBatch* out);
  // Returns true when *out now holds a batch from the reply.
  bool on_reply(wire::SampleReply* reply, int batch_size, TransitionBatch* out);
  // After a Hello answered by the same replay: writes off the requests it no longer holds (their replies, or the
  // requests themselves, were lost with a connection), so that as many are issued again.
  void reconcile(const wire::HelloReply& reply);
  // At a fresh session: warns when the replay's samples per insert are not those options.samples_per_insert asks.
  void compare_ratio(const wire::HelloReply& reply, int batch_size) const;
  // At a fresh session: as many batches per request as asked for and the replay serves in one sample.
  void fit_requests(const wire::HelloReply& reply, int batch_size);

  ReplayConnection connection_;
  ReplaySourceOptions options_;
  std::shared_ptr<spdlog::logger> log_;
  int obs_dim_, act_dim_;

  std::deque<uint64_t> in_flight_;  // request ids, oldest first
  int per_request_ = 1;             // batches per request in this session
  TransitionBatch pending_;         // the last reply of several batches, taken_ of its pending_count_ handed out
  int taken_ = 0, pending_count_ = 0;
  uint64_t next_request_ = 1;
  bool has_stats_ = false;
  wire::ReplayStats stats_;
  std::vector<wire::EpisodeStat> episodes_;
  double wait_s_ = 0;
  wire::Envelope request_, reply_;  // reused, so their buffers are allocated once
};

}  // namespace es
