#include "learner/replay_source.h"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace es {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

ReplaySource::ReplaySource(zmq::context_t& context, std::string endpoint, const wire::Identity& me,
                           ReplaySourceOptions options, std::shared_ptr<spdlog::logger> log)
    : connection_(context, std::move(endpoint), me, options.connection, log),
      options_(options),
      log_(std::move(log)),
      obs_dim_(me.obs_dim),
      act_dim_(me.act_dim) {
  if (options_.prefetch < 1) throw std::invalid_argument("--prefetch must be at least 1");
  if (options_.batches_per_request < 1) throw std::invalid_argument("--batches-per-request must be at least 1");
}

void ReplaySource::top_up(int batch_size) {
  while (connection_.in_session() && static_cast<int>(in_flight_.size()) < options_.prefetch) {
    wire::SampleRequest& r = *request_.mutable_sample_request();
    r.set_request_id(next_request_);
    r.set_batch_size(static_cast<uint32_t>(batch_size * per_request_));
    if (!connection_.send(request_)) return;
    in_flight_.push_back(next_request_++);
  }
}

bool ReplaySource::on_reply(wire::SampleReply* reply, int batch_size, TransitionBatch* out) {
  const auto it = std::find(in_flight_.begin(), in_flight_.end(), reply->request_id());
  if (it == in_flight_.end()) return false;  // written off with a replay that went away
  in_flight_.erase(it);
  if (reply->has_stats()) {
    stats_.Swap(reply->mutable_stats());
    has_stats_ = true;
    for (const wire::ActorStats& a : stats_.actors())
      episodes_.insert(episodes_.end(), a.recent_episodes().begin(), a.recent_episodes().end());
  }
  const int requested = batch_size * per_request_;
  if (!reply->error().empty())
    throw std::runtime_error("es-replay at " + connection_.endpoint() + " refused a request for " +
                             std::to_string(requested) + " transitions: " + reply->error());
  std::string error = reply->count() == static_cast<uint32_t>(requested)
                          ? wire::decode(*reply, obs_dim_, act_dim_, per_request_ == 1 ? out : &pending_)
                          : "count " + std::to_string(reply->count()) + ", requested " + std::to_string(requested);
  if (!error.empty()) {
    log_->warn("dropped a malformed sample from es-replay at {}: {}", connection_.endpoint(), error);
    return false;
  }
  if (per_request_ > 1) {
    pending_count_ = per_request_;
    taken_ = 0;
    take_pending(batch_size, out);
  }
  return true;
}

void ReplaySource::take_pending(int batch_size, TransitionBatch* out) {
  const auto to = fields(*out);
  const auto from = fields(std::as_const(pending_));
  for (size_t f = 0; f < to.size(); ++f) *to[f] = from[f]->middleCols(taken_ * batch_size, batch_size);
  ++taken_;
}

bool ReplaySource::next(int batch_size, TransitionBatch* out) {
  if (taken_ < pending_count_) {
    take_pending(batch_size, out);
    return true;
  }
  const auto start = Clock::now();
  bool got = false;
  do {
    top_up(batch_size);
    auto event = connection_.receive(0, !in_flight_.empty(), &reply_);
    if (event == ReplayConnection::Event::kNothing) {
      if (options_.before_wait) options_.before_wait();
      const auto wait_start = Clock::now();
      event = connection_.receive(std::max(0.0, options_.wait_s - seconds_since(start)), !in_flight_.empty(), &reply_);
      wait_s_ += seconds_since(wait_start);
    }
    if (event == ReplayConnection::Event::kFreshSession) {
      in_flight_.clear();
      compare_ratio(connection_.session_reply(), batch_size);
      fit_requests(connection_.session_reply(), batch_size);
    }
    if (event == ReplayConnection::Event::kResumedSession) reconcile(connection_.session_reply());
    if (event == ReplayConnection::Event::kMessage) {
      if (reply_.has_sample_reply()) got = on_reply(reply_.mutable_sample_reply(), batch_size, out);
      else log_->warn("es-replay sent a learner a message of body {}", static_cast<int>(reply_.body_case()));
    }
  } while (!got && seconds_since(start) < options_.wait_s);
  top_up(batch_size);  // the next batches are sampled while this one is used
  return got;
}

bool ReplaySource::finish(const wire::RunFinished& done, double timeout_s) {
  wire::Envelope message;
  *message.mutable_run_finished() = done;
  const auto start = Clock::now();
  bool sent = false;
  while (seconds_since(start) < timeout_s) {
    if (!sent) sent = connection_.send(message);
    const auto event = connection_.receive(std::max(0.0, timeout_s - seconds_since(start)), sent, &reply_);
    // A new Hello's answer: the replay may have restarted, or not seen the message; taking it twice is harmless.
    if (event == ReplayConnection::Event::kFreshSession || event == ReplayConnection::Event::kResumedSession)
      sent = false;
    if (event != ReplayConnection::Event::kMessage) continue;
    if (reply_.has_run_finished()) return true;
    // Replies to the requests still in flight pass by; a refusal of the message comes as a SampleReply's error.
    if (reply_.has_sample_reply() && reply_.sample_reply().request_id() == 0 &&
        !reply_.sample_reply().error().empty()) {
      log_->warn("es-replay at {} did not take the end of the run: {}", connection_.endpoint(),
                 reply_.sample_reply().error());
      return false;
    }
  }
  log_->warn("es-replay at {} did not answer the end of the run within {:.0f} s: its actors are held until they "
             "are stopped", connection_.endpoint(), timeout_s);
  return false;
}

void ReplaySource::reconcile(const wire::HelloReply& reply) {
  const auto written_off = std::erase_if(in_flight_, [&](uint64_t id) {
    return std::find(reply.unanswered().begin(), reply.unanswered().end(), id) == reply.unanswered().end();
  });
  if (written_off > 0)
    log_->warn("the connection to es-replay at {} was cut: {} sample requests went unanswered; asking again",
               connection_.endpoint(), written_off);
}

// es-launch gives every process the same flags, so the two agree unless one was given its own (--learner-args
// "--batch-size ...", --replay-args "--samples-per-insert ..."): then the run trains at another update-to-data
// ratio than this learner's --utd, which is worth a line in its log, not a refusal (it may be meant).
void ReplaySource::compare_ratio(const wire::HelloReply& reply, int batch_size) const {
  const double theirs = reply.samples_per_insert(), ours = options_.samples_per_insert;
  if (theirs <= 0 || ours <= 0 || theirs == ours) return;
  log_->warn("es-replay at {} samples {} transitions per transition inserted, where this learner's --batch-size x "
             "--utd asks for {}: it makes {:.3g} updates per env step", connection_.endpoint(), theirs, ours,
             theirs / batch_size);
}

void ReplaySource::fit_requests(const wire::HelloReply& reply, int batch_size) {
  const int wanted = options_.batches_per_request;
  if (reply.max_sample_batch() == 0) {  // an older replay, which does not say
    per_request_ = 1;
    if (wanted > 1)
      log_->warn("es-replay at {} does not say how many transitions it samples at once: one batch per request",
                 connection_.endpoint());
    return;
  }
  const auto most = static_cast<int>(reply.max_sample_batch() / static_cast<uint32_t>(batch_size));
  per_request_ = std::clamp(most, 1, wanted);
  if (per_request_ < wanted)
    log_->warn("es-replay at {} samples at most {} transitions at once: {} batches of {} per request, not {}",
               connection_.endpoint(), reply.max_sample_batch(), per_request_, batch_size, wanted);
}

void ReplaySource::take_episodes(std::vector<wire::EpisodeStat>* out) {
  out->insert(out->end(), episodes_.begin(), episodes_.end());
  episodes_.clear();
}

}  // namespace es
