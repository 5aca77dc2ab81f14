#include "actor/replay_sink.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "actor/patient_wait.h"

namespace es {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

ReplaySink::ReplaySink(zmq::context_t& context, std::string endpoint, const wire::Identity& me,
                       ReplaySinkOptions options, std::shared_ptr<spdlog::logger> log, const std::atomic<bool>& stop)
    : connection_(context, std::move(endpoint), me, options.connection, log),
      options_(options),
      log_(std::move(log)),
      stop_(stop),
      window_(options.window),
      open_(static_cast<size_t>(std::max(options.envs, 1))) {
  if (options_.window < 1) throw std::invalid_argument("--window must be at least 1");
  if (options_.envs < 1) throw std::invalid_argument("--envs must be at least 1");
}

void ReplaySink::connect(double timeout_s) {
  const auto in_session = [this] {
    pump(0.1);
    return connection_.in_session();
  };
  wait_patiently(in_session, "es-replay at " + connection_.endpoint(), timeout_s, stop_, *log_);
}

bool ReplaySink::pump(double timeout_s) {
  switch (connection_.receive(timeout_s, !in_flight_.empty(), &reply_)) {
    case ReplayConnection::Event::kNothing:
      return false;
    case ReplayConnection::Event::kMessage:
      if (reply_.has_insert_ack()) on_ack(reply_.insert_ack());
      else log_->warn("es-replay sent an actor a message of body {}", static_cast<int>(reply_.body_case()));
      return true;
    case ReplayConnection::Event::kFreshSession:
      if (!in_flight_.empty()) {
        log_->warn("{} unacknowledged messages were lost with the old replay", in_flight_.size());
        counters_.lost += static_cast<int64_t>(in_flight_.size());
        in_flight_.clear();
        in_flight_batches_ = 0;
      }
      return true;
    case ReplayConnection::Event::kResumedSession:
      reconcile(connection_.session_reply());
      return true;
  }
  return false;
}

void ReplaySink::reconcile(const wire::HelloReply& reply) {
  int64_t answered = 0, never_arrived = 0;
  for (auto it = in_flight_.begin(); it != in_flight_.end();) {
    if (std::find(reply.unanswered().begin(), reply.unanswered().end(), it->sequence) != reply.unanswered().end()) {
      ++it;
      continue;
    }
    // Answered (stored, as well-formed batches are) with the ack lost, or lost on the way in.
    if (it->sequence <= reply.last_sequence()) {
      ++answered;
      counters_.transitions_acked += it->transitions;
    } else {
      ++never_arrived;
    }
    in_flight_batches_ -= it->batches;
    it = in_flight_.erase(it);
  }
  counters_.acked += answered;
  counters_.lost += never_arrived;
  if (answered + never_arrived > 0)
    log_->warn("the connection to es-replay at {} was cut: {} acks were lost with it (their batches were answered), "
               "{} batches never reached it", connection_.endpoint(), answered, never_arrived);
}

void ReplaySink::on_ack(const wire::InsertAck& ack) {
  const auto it = std::find_if(in_flight_.begin(), in_flight_.end(),
                               [&](const InFlight& f) { return f.sequence == ack.sequence(); });
  if (ack.run_finished() && !run_finished_) log_->info("es-replay says the run is finished: a learner reached its end");
  run_finished_ = run_finished_ || ack.run_finished();
  if (it == in_flight_.end()) return;  // a message already written off
  if (ack.accepted()) {
    ++counters_.acked;
    counters_.transitions_acked += it->transitions;
    window_ = ack.held() ? 1 : std::min(options_.window, window_ + 1);
  } else {
    ++counters_.refused;
    log_->warn("es-replay refused batch {}: {}", ack.sequence(), ack.error());
  }
  in_flight_batches_ -= it->batches;
  in_flight_.erase(it);
}

void ReplaySink::add_episodes(const TransitionBatch& b, wire::Transitions* msg) {
  for (Eigen::Index i = 0; i < b.size(); ++i) {
    OpenEpisode& open = open_[static_cast<size_t>(transitions_seen_++ % options_.envs)];
    open.episode_return += b.reward(i);
    ++open.length;
    const bool terminated = b.terminated(i) != 0.0f;
    if (!terminated && b.truncated(i) == 0.0f) continue;
    wire::EpisodeStat* e = msg->add_episodes();
    e->set_episode_return(open.episode_return);
    e->set_length(static_cast<uint32_t>(open.length));
    e->set_terminated(terminated);
    open = {};
  }
}

void ReplaySink::add(const TransitionBatch& batch) {
  wire::Transitions& msg = *message_.mutable_transitions();
  if (packed_batches_ > 0 && msg.policy_version() != policy_version_) send_packed();
  if (packed_batches_ == 0) {
    wire::encode(batch, &msg);
    msg.clear_episodes();
    msg.set_policy_version(policy_version_);
  } else {
    wire::append(batch, &msg);
  }
  add_episodes(batch, &msg);
  ++packed_batches_;
  env_steps_ += batch.size();
  const bool full =
      msg.count() + batch.size() > options_.max_transitions_per_message || packed_batches_ >= options_.window;
  if (window_ < options_.window || full) send_packed();
}

void ReplaySink::send_packed() {
  wire::Transitions& msg = *message_.mutable_transitions();
  msg.set_env_steps(static_cast<uint64_t>(env_steps_));
  // Acks are read only when the window is full: reading them as they come would cost a check of the socket per
  // message, and the window holds them meanwhile. Until it is sent: a replay that goes away at the moment of
  // sending is waited for like a full window.
  for (;;) {
    if (!await_room(packed_batches_, /*within_grace=*/true)) {
      ++counters_.dropped;
      packed_batches_ = 0;
      return;
    }
    msg.set_sequence(next_sequence_);
    msg.set_ack_wait_s(counters_.ack_wait_s);
    if (connection_.send(message_)) break;
  }
  in_flight_.push_back({next_sequence_++, msg.count(), packed_batches_});
  in_flight_batches_ += packed_batches_;
  ++counters_.sent;
  packed_batches_ = 0;
}

bool ReplaySink::await_room(int batches, bool within_grace) {
  // A message of more batches than the window (which narrowed while they were packed) waits for an empty one.
  const auto no_room = [&] {
    return !connection_.in_session() || (in_flight_batches_ > 0 && in_flight_batches_ + batches > window_);
  };
  if (!no_room()) return true;
  const auto start = Clock::now();
  bool room = true;
  while (no_room()) {
    if (within_grace ? stopping() : stop_.load(std::memory_order_relaxed)) {
      room = false;
      break;
    }
    pump(0.05);
  }
  counters_.ack_wait_s += seconds_since(start);
  return room;
}

void ReplaySink::wait_for_room() { await_room(packed_batches_ + 1, /*within_grace=*/false); }

void ReplaySink::drain(double timeout_s) {
  drain_until_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  if (packed_batches_ > 0) send_packed();
  while (!in_flight_.empty() && !stopping()) pump(0.05);
  drain_until_.reset();
  counters_.unconfirmed = static_cast<int64_t>(in_flight_.size());
  if (in_flight_.empty()) return;
  int64_t transitions = 0;
  for (const InFlight& m : in_flight_) transitions += m.transitions;
  log_->warn("{} messages ({} transitions) still unacknowledged by es-replay at {} when the drain ended",
             in_flight_.size(), transitions, connection_.endpoint());
}

bool ReplaySink::stopping() {
  if (drain_until_ && Clock::now() >= *drain_until_) return true;
  if (!stop_.load(std::memory_order_relaxed)) return false;
  if (!stopped_at_) stopped_at_ = Clock::now();
  return seconds_since(*stopped_at_) >= options_.stop_grace_s;
}

}  // namespace es
