#include "actor/replay_connection.h"

#include "actor/zmq_calls.h"
#include "proto/zmq_io.h"

namespace es {
namespace {

const char* role_name(wire::Role role) { return role == wire::ROLE_ACTOR ? "actor" : "learner"; }

constexpr double kConnectPoll_s = 0.02;  // how often a Hello that could not be sent (no connection) is retried

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

ReplayConnection::ReplayConnection(zmq::context_t& context, std::string endpoint, const wire::Identity& me,
                                   ReplayConnectionOptions options, std::shared_ptr<spdlog::logger> log)
    : socket_(context, zmq::socket_type::dealer),
      endpoint_(std::move(endpoint)),
      options_(options),
      log_(std::move(log)),
      last_activity_(Clock::now()) {
  *hello_.mutable_hello() = wire::make_hello(me, wire::random_incarnation());
  wire::configure(socket_);
  socket_.set(zmq::sockopt::routing_id, wire::routing_id(hello_.hello()));
  socket_.set(zmq::sockopt::immediate, true);
  connect_or_throw(socket_, endpoint_);
}

void ReplayConnection::say_hello() {
  const auto now = Clock::now();
  // Fails while no connection is up (ZMQ_IMMEDIATE): then it is tried again soon, so a replay that comes back
  // is greeted at once; said and unanswered, it is said again after hello_every_s.
  const bool said = wire::send(socket_, hello_, zmq::send_flags::dontwait);
  if (said) last_activity_ = now;
  next_hello_ = now + seconds(said ? options_.hello_every_s : kConnectPoll_s);
}

void ReplayConnection::begin_handshake(bool forgotten) {
  state_ = State::kHandshake;
  forgotten_ = forgotten_ || forgotten;
  say_hello();
}

bool ReplayConnection::send(const wire::Envelope& envelope) {
  if (state_ != State::kSession) return false;
  if (!wire::send(socket_, envelope, zmq::send_flags::dontwait)) {
    log_->warn("es-replay at {} is unreachable; saying Hello until it answers", endpoint_);
    begin_handshake(/*forgotten=*/false);
    return false;
  }
  last_activity_ = Clock::now();
  return true;
}

ReplayConnection::Event ReplayConnection::receive(double timeout_s, bool awaiting, wire::Envelope* out) {
  const auto now = Clock::now();
  if (state_ == State::kSession && awaiting && now - last_activity_ > seconds(options_.silence_s)) {
    // Normal while the replay holds this peer back (its warm-up, its rate limiter); a restart is told apart later.
    log_->log(holding_ ? spdlog::level::debug : spdlog::level::info,
              "es-replay at {} has not answered for {:.0f} s; saying Hello to see whether it is there", endpoint_,
              options_.silence_s);
    begin_handshake(/*forgotten=*/false);
  } else if (state_ == State::kHandshake && now >= next_hello_) {
    say_hello();
  }
  auto wait = seconds(timeout_s);
  if (state_ == State::kHandshake) wait = std::min(wait, next_hello_ - now);
  auto received =
      wire::receive(socket_, /*router=*/false, std::chrono::duration_cast<std::chrono::milliseconds>(wait));
  if (!received) return Event::kNothing;
  last_activity_ = Clock::now();
  if (!received->error.empty()) {
    log_->warn("dropped a message from es-replay at {}: {}", endpoint_, received->error);
    return Event::kNothing;
  }
  if (received->envelope.has_hello_reply()) return on_hello_reply(received->envelope.hello_reply());
  // Replies arriving mid-handshake are the old session's, and stay valid if it resumes.
  holding_ = false;
  *out = std::move(received->envelope);
  return Event::kMessage;
}

ReplayConnection::Event ReplayConnection::on_hello_reply(const wire::HelloReply& reply) {
  if (!reply.accepted()) {
    if (reply.reason().starts_with(wire::kPeerIdInUse)) {
      // Said again until the holder is gone; loudly now and then, as it may be a second process under this id.
      const auto now = Clock::now();
      if (now >= next_in_use_warning_) {
        log_->warn("es-replay at {} refuses this {} for now: {}", endpoint_, role_name(hello_.hello().role()),
                   reply.reason());
        next_in_use_warning_ = now + std::chrono::seconds(30);
      }
      return Event::kNothing;
    }
    if (!reply.reason().starts_with(wire::kSendHelloFirst)) {
      // Said from this side where the replay's identity shows it ("peer" is then the replay).
      const std::string ours = wire::incompatibility(hello_.hello(), reply.server());
      throw std::runtime_error("es-replay at " + endpoint_ + " refused this " + role_name(hello_.hello().role()) +
                               ": " + (ours.empty() ? reply.reason() : ours));
    }
    // The replay holds no handshake of ours. Mid-handshake this answers a message sent before our Hello, which
    // is on its way; in a session, the replay restarted (or forgot an idle peer).
    forgotten_ = true;
    if (state_ == State::kSession) {
      log_->warn("es-replay at {} no longer knows this peer (it restarted); saying Hello again", endpoint_);
      begin_handshake(/*forgotten=*/true);
    }
    return Event::kNothing;
  }
  run_finished_ = reply.run_finished();
  if (state_ == State::kSession) return Event::kNothing;  // the answer to a Hello said twice
  state_ = State::kSession;
  session_reply_ = reply;
  const uint64_t incarnation = reply.server().incarnation();
  const bool fresh = forgotten_ || replay_incarnation_ != incarnation;
  const bool first = !replay_incarnation_;
  replay_incarnation_ = incarnation;
  forgotten_ = false;
  if (!fresh) {
    if (!holding_)
      log_->info("es-replay at {} answered: it is there, holding this peer back (rate limiting); waiting", endpoint_);
    holding_ = true;
    return Event::kResumedSession;
  }
  holding_ = false;
  if (first) log_->info("connected to es-replay at {}", endpoint_);
  else log_->warn("es-replay at {} restarted; a new session begins", endpoint_);
  return Event::kFreshSession;
}

}  // namespace es
