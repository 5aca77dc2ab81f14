#include "replay/replay_server.h"

#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "common/env_digest.h"
#include "replay/snapshot.h"

namespace es {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kBurst = 256;  // messages read from one socket before the other gets a turn
constexpr size_t kGapWarning = kRefusalKinds;  // the throttled-log kind after the refusal reasons
constexpr size_t kMaxLearners = 1024;
constexpr size_t kMaxPeerIdBytes = 256;
constexpr std::chrono::seconds kTickEvery{1};
constexpr std::chrono::seconds kStatusEvery{30};
constexpr std::chrono::minutes kForgetLearnersAfter{10};
// Room left in a SampleReply for ReplayStats (at most kMaxActors ActorStats and kMaxEpisodesPerReport episodes).
constexpr size_t kStatsReserveBytes = size_t{2} << 20;

std::vector<std::string> warning_kinds() {
  std::vector<std::string> kinds;
  for (int k = 0; k < kRefusalKinds; ++k) kinds.emplace_back(name(static_cast<Refusal>(k)));
  kinds.emplace_back("sequence_gap");
  return kinds;
}

std::string journal_prefix(const ReplayServerConfig& c) { return c.snapshot_path + ".journal"; }

// A replay started afresh on a path holding an earlier one's snapshot and journal: the snapshot is kept beside as
// <path>.before (until the next fresh start), the journal removed.
void set_aside_earlier(const ReplayServerConfig& c, spdlog::logger& log) {
  if (std::filesystem::exists(c.snapshot_path)) {
    std::error_code ec;
    std::filesystem::rename(c.snapshot_path, c.snapshot_path + ".before", ec);
    if (ec) throw std::runtime_error(c.snapshot_path + ": cannot set the earlier snapshot aside: " + ec.message());
    log.warn("{} was not restored (no --restore): kept as {}.before", c.snapshot_path, c.snapshot_path);
  }
  if (const size_t n = remove_journal(journal_prefix(c)))
    log.info("removed the {} journal segments of an earlier replay at {}.* (not restored)", n, journal_prefix(c));
}

ReplayState initial_state(const ReplayServerConfig& c, spdlog::logger& log) {
  if (c.max_unacked < 1) throw std::invalid_argument("max unacked batches per actor must be at least 1");
  if (c.max_queued < 1) throw std::invalid_argument("max queued sample requests per learner must be at least 1");
  if (!(c.snapshot_every_s >= 0)) throw std::invalid_argument("--snapshot-every-s must be non-negative");
  if (!c.restore) return ReplayState(c.shape);
  if (c.snapshot_path.empty())
    throw std::invalid_argument("--restore needs a snapshot path (--snapshot-path or --run-dir)");
  const std::string journal = journal_prefix(c);
  const bool has_snapshot = std::filesystem::exists(c.snapshot_path);
  if (!has_snapshot && journal_segments(journal).empty())
    throw std::runtime_error("--restore: no snapshot at " + c.snapshot_path + ", nor a journal at " + journal + ".*");
  const auto start = Clock::now();
  // A replay that died before its first snapshot has its journal alone.
  ReplayState state =
      has_snapshot ? read_snapshot(c.snapshot_path, c.shape, c.accept_env_change) : ReplayState(c.shape);
  if (digests_differ(state.env_digest, c.shape.env_digest))
    log.warn("{}: going on (--accept-env-change); the buffer holds both envs' transitions until the old ones are "
             "overwritten", env_change("the replay snapshot", state.env_digest, c.shape.env_digest));
  state.env_digest = c.shape.env_digest;  // what the next snapshot's new transitions come from
  if (has_snapshot)
    log.info("restored {} transitions ({} inserted, {} sampled, {} actors) from {} in {:.2f} s", state.buffer.size(),
             state.buffer.total_added(), state.sampled, state.actors.size(), c.snapshot_path,
             std::chrono::duration<double>(Clock::now() - start).count());
  const JournalSummary read =
      read_journal(journal, {.env_id = c.shape.env_id, .obs_dim = c.shape.obs_dim, .act_dim = c.shape.act_dim},
                   state.buffer.total_added(), [&](JournalRecord& r) {
                     ActorRecord& actor = state.actors.restored(r.routing_id, r.peer_id, r.incarnation);
                     state.actors.advance(actor, r.meta.sequence());
                     store_batch(state, actor, r.meta, r.batch);
                   });
  // Samples are not journaled. The learner sampled at the ratio meanwhile, within the limiter's tolerance, so the
  // journal's inserts take the balance to the window's top at most, rather than owe the learner their samples again.
  if (const double over = state.limiter.diff() - state.limiter.max_diff(); over > 0)
    state.limiter.sampled(static_cast<int64_t>(std::ceil(over)));
  if (read.segments > 0)
    log.info(
        "read {} transitions in {} batches stored after {} from the journal ({} segments): {} transitions "
        "({} inserted) in all",
        read.transitions, read.batches, has_snapshot ? "the snapshot" : "the start", read.segments, state.buffer.size(),
        state.buffer.total_added());
  if (state.finished_by)
    log.info(
        "the run had finished (learner incarnation {:x}): actors are told to stop until a learner of another "
        "incarnation says Hello",
        *state.finished_by);
  if (!read.stopped.empty())
    log.warn(
        "the journal ends early: {}; what it held after that is lost (a torn last record is a batch never "
        "acknowledged)",
        read.stopped);
  return state;
}

// Bytes one sampled transition takes in a SampleReply: obs, action, reward, next_obs as float32, terminated as a byte.
size_t reply_bytes_per_transition(int obs_dim, int act_dim) {
  return sizeof(float) * static_cast<size_t>(2 * obs_dim + act_dim + 1) + 1;
}

void bind_or_throw(zmq::socket_t& socket, const std::string& endpoint, const char* flag) {
  try {
    socket.bind(endpoint);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(std::string(flag) + " " + endpoint + ": cannot bind: " + e.what());
  }
}

Refusal classify(const wire::Received& msg) {
  if (msg.error.starts_with("expected ")) return Refusal::kFraming;  // zmq_io's frame-count message
  if (msg.bytes > wire::kMaxMessageBytes) return Refusal::kOversized;
  return Refusal::kUnparsable;
}

// "a sample_request", from the Envelope's oneof.
std::string body_name(const wire::Envelope& envelope) {
  const auto* field = wire::Envelope::descriptor()->FindFieldByNumber(static_cast<int>(envelope.body_case()));
  return field ? "a " + field->name() : "an unknown Envelope body";
}

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
Clock::duration duration(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// Adds the closed interval to total once nothing waits any more; opens one when something starts waiting.
void account_wait(bool waiting, std::optional<Clock::time_point>& since, double& total, Clock::time_point now) {
  if (waiting && !since) since = now;
  if (!waiting && since) {
    total += seconds(now - *since);
    since.reset();
  }
}

double open_wait(const std::optional<Clock::time_point>& since, Clock::time_point now) {
  return since ? seconds(now - *since) : 0.0;
}

// The refusal of a Hello under a peer_id that a connected process of this role holds: clients say Hello again.
std::string in_use(const std::string& peer_id, const char* role, uint64_t holder_incarnation, const char* advice) {
  std::ostringstream why;
  why << wire::kPeerIdInUse << " '" << printable(peer_id) << "' is held by another connected " << role
      << " (incarnation " << std::hex << holder_incarnation << "): " << advice << "; saying Hello again until it is "
      << "gone";
  return why.str();
}

}  // namespace

ReplayServer::ReplayServer(ReplayServerConfig config, std::shared_ptr<spdlog::logger> log)
    : config_(std::move(config)),
      log_(std::move(log)),
      warnings_(log_, warning_kinds()),
      state_(initial_state(config_, *log_)),
      sampler_(config_.seed),
      mine_(wire::make_hello({.role = wire::ROLE_REPLAY,
                              .peer_id = "replay",
                              .env_id = config_.shape.env_id,
                              .obs_dim = config_.shape.obs_dim,
                              .act_dim = config_.shape.act_dim,
                              .algo = config_.algo,
                              .env_digest = config_.shape.env_digest},
                             wire::random_incarnation())),
      max_batch_(std::min<int64_t>(
          state_.limiter.max_sample_batch(),
          static_cast<int64_t>((wire::kMaxMessageBytes - kStatsReserveBytes) /
                               reply_bytes_per_transition(config_.shape.obs_dim, config_.shape.act_dim)))),
      actor_side_(context_),
      learner_side_(context_) {
  for (auto* socket : {&actor_side_.socket, &learner_side_.socket}) {
    wire::configure(*socket);
    // A restarted peer reconnects under the same routing id; without handover ZeroMQ would ignore it until the
    // old connection timed out.
    socket->set(zmq::sockopt::router_handover, 1);
    // A lost machine's connection is closed after 10 s without an answer to these pings (TCP alone keeps it for
    // hours), so the actor id it held is free again (check_peer_id_free).
    socket->set(zmq::sockopt::heartbeat_ivl, 2000);
    socket->set(zmq::sockopt::heartbeat_timeout, 10000);
  }
  bind_or_throw(actor_side_.socket, config_.actor_bind, "--actor-bind");
  bind_or_throw(learner_side_.socket, config_.learner_bind, "--learner-bind");
  actor_endpoint_ = actor_side_.socket.get(zmq::sockopt::last_endpoint);
  learner_endpoint_ = learner_side_.socket.get(zmq::sockopt::last_endpoint);
  // Once the sockets are bound (a replay refused its port leaves no segment behind), past the segments restored.
  // An earlier replay's snapshot and journal, not restored, would be taken for this one's by a later restore.
  if (!config_.restore && !config_.snapshot_path.empty()) set_aside_earlier(config_, *log_);
  if (config_.journal && !config_.snapshot_path.empty())
    journal_ =
        std::make_unique<JournalWriter>(journal_prefix(config_), JournalHeader{.env_id = config_.shape.env_id,
                                                                               .obs_dim = config_.shape.obs_dim,
                                                                               .act_dim = config_.shape.act_dim});
  const auto now = Clock::now();
  next_snapshot_ = now + duration(config_.snapshot_every_s);
  next_tick_ = now + kTickEvery;
  next_status_ = now + kStatusEvery;
  publish_stats(now);
  log_->info("serving {} (obs {}, act {}): actors on {}, learners on {}; capacity {}, min size {}, "
             "{} samples per insert, error buffer {}, batches up to {}",
             config_.shape.env_id, config_.shape.obs_dim, config_.shape.act_dim, actor_endpoint_, learner_endpoint_,
             config_.shape.capacity, config_.shape.limiter.min_size_to_sample, config_.shape.limiter.samples_per_insert,
             config_.shape.limiter.error_buffer, max_batch_);
}

void ReplayServer::run(const std::atomic<bool>& stop) {
  // The loop waits on the sockets' ZMQ_FDs itself: zmq_poll checks each socket's mailbox before and after every
  // wait, several syscalls per socket per wakeup. A ZMQ_FD signals only new activity (edge-triggered), so a socket
  // is waited on only once a read found it empty, with no send on it since (a send may take in its activity).
  pollfd fds[] = {{.fd = actor_side_.socket.get(zmq::sockopt::fd), .events = POLLIN, .revents = 0},
                  {.fd = learner_side_.socket.get(zmq::sockopt::fd), .events = POLLIN, .revents = 0}};
  while (!stop.load()) {
    // Above the held-bytes bound the actor socket is left unread: libzmq's queue and then TCP push back.
    const bool actors_open = held_bytes_ < config_.max_held_bytes;
    const auto now = Clock::now();
    if (actors_open && actor_side_.unread) actor_side_.unread = read_burst(actor_side_, now);
    if (learner_side_.unread) learner_side_.unread = read_burst(learner_side_, now);
    make_progress(now);
    periodic(now);
    publish_stats(now);
    if ((actors_open && actor_side_.unread) || learner_side_.unread) continue;
    fds[0].events = actors_open ? POLLIN : 0;
    if (::poll(fds, 2, static_cast<int>(kPollInterval.count())) < 0) {
      if (errno != EINTR) throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
      continue;  // a signal (SIGTERM): stop is checked next
    }
    actor_side_.unread = actor_side_.unread || fds[0].revents != 0;
    learner_side_.unread = fds[1].revents != 0;
  }
}

bool ReplayServer::read_burst(Side& side, Clock::time_point now) {
  for (int n = 0; n < kBurst; ++n) {
    auto msg = wire::receive(side.socket, /*router=*/true);
    if (!msg) return false;
    if (&side == &actor_side_) on_actor_message(*msg, now);
    else on_learner_message(*msg, now);
    // What the message allows is answered before the next read, so the read that finds the socket empty comes
    // after the answers and the loop can wait on the socket at once.
    make_progress(now);
  }
  return true;
}

void ReplayServer::on_actor_message(wire::Received& msg, Clock::time_point now) {
  const std::string& rid = msg.routing_id;
  ActorRecord* actor = state_.actors.find(rid);
  const bool known = actor != nullptr && actor->accepted;
  if (known) actor->last_seen = now;
  if (!msg.error.empty()) {
    refuse(classify(msg), "actor", rid, msg.error);
    if (known) ack(rid, 0, msg.error);
    return;
  }
  wire::Envelope& envelope = msg.envelope;
  if (envelope.has_hello()) {
    const wire::Hello& hello = envelope.hello();
    // Clients say Hello again after a silence (e.g. while the limiter holds their batches): not news.
    const bool again = known && actor->incarnation == hello.incarnation();
    std::string reason = check_hello(hello, wire::ROLE_ACTOR);
    if (reason.empty()) reason = check_peer_id_free(hello.peer_id(), rid);
    if (reason.empty() && state_.actors.hello(rid, hello, now) == nullptr)
      reason = "too many actors (" + std::to_string(ActorTable::kMaxActors) + ")";
    if (!reason.empty()) refuse(Refusal::kIncompatible, "actor", rid, reason);
    else log_->log(again ? spdlog::level::debug : spdlog::level::info, "actor '{}' (incarnation {:x}) connected",
                   printable(hello.peer_id()), hello.incarnation());
    reply_hello(actor_side_, rid, reason);
    return;
  }
  if (!known) {
    refuse(Refusal::kNoHello, "actor", rid, "a message before an accepted Hello");
    reply_hello(actor_side_, rid, std::string(wire::kSendHelloFirst));
    return;
  }
  if (envelope.has_transitions()) {
    on_transitions(rid, *actor, *envelope.mutable_transitions());
    return;
  }
  const std::string error = "the actor socket does not take " + body_name(envelope);
  refuse(Refusal::kWrongBody, "actor", rid, error);
  ack(rid, 0, error);
}

void ReplayServer::on_transitions(const std::string& rid, ActorRecord& actor, wire::Transitions& msg) {
  const uint64_t sequence = msg.sequence();
  const uint64_t previous = actor.last_sequence;
  // The sequence is checked (and consumed) first: a batch refused below for its content is not a gap.
  switch (state_.actors.advance(actor, sequence)) {
    case SequenceCheck::kStale: {
      const std::string error = "sequence " + std::to_string(sequence) + " after " + std::to_string(previous) +
                                ": a duplicate or older batch (sequences start at 1 and increase)";
      refuse(Refusal::kOutOfOrder, "actor", rid, error);
      ack(rid, sequence, error);
      return;
    }
    case SequenceCheck::kGap:
      warnings_.warn(kGapWarning, "actor '" + printable(actor.peer_id) + "' skipped " +
                                      std::to_string(sequence - previous - 1) + " batch(es): sequence " +
                                      std::to_string(sequence) + " after " + std::to_string(previous));
      break;
    case SequenceCheck::kNext:
      break;
  }
  if (actor.held >= config_.max_unacked) {
    const std::string error = "more than " + std::to_string(config_.max_unacked) +
                              " unacknowledged batches: the actor's window is larger than the replay holds";
    refuse(Refusal::kWindowFull, "actor", rid, error);
    ack(rid, sequence, error);
    return;
  }
  if (const std::string error = wire::decode(msg, config_.shape.obs_dim, config_.shape.act_dim, &decoded_);
      !error.empty()) {
    refuse(Refusal::kBadBatch, "actor", rid, error);
    ack(rid, sequence, error);
    return;
  }
  // Inserts are stored in arrival order, so once one is held every later one queues behind it.
  if (held_.empty() && may_insert()) {
    store(rid, actor, msg, decoded_, /*held=*/false);
    return;
  }
  for (auto* field : {msg.mutable_obs(), msg.mutable_action(), msg.mutable_reward(), msg.mutable_next_obs(),
                      msg.mutable_terminated(), msg.mutable_truncated()})
    std::string().swap(*field);  // the floats live on in the decoded batch; release their capacity too
  const size_t bytes = sizeof(float) * static_cast<size_t>(decoded_.obs.size() + decoded_.action.size() +
                                                           decoded_.reward.size() + decoded_.next_obs.size() +
                                                           decoded_.terminated.size() + decoded_.truncated.size());
  held_.push_back({.routing_id = rid, .incarnation = actor.incarnation, .meta = std::move(msg),
                   .batch = std::move(decoded_), .bytes = bytes});
  decoded_ = TransitionBatch{};
  held_bytes_ += bytes;
  ++actor.held;
}

void ReplayServer::on_learner_message(wire::Received& msg, Clock::time_point now) {
  const std::string& rid = msg.routing_id;
  const auto it = learners_.find(rid);
  LearnerRecord* learner = it == learners_.end() ? nullptr : &it->second;
  if (learner) learner->last_seen = now;
  if (!msg.error.empty()) {
    refuse(classify(msg), "learner", rid, msg.error);
    if (learner) refuse_request(rid, 0, msg.error);
    return;
  }
  const wire::Envelope& envelope = msg.envelope;
  if (envelope.has_hello()) {
    const wire::Hello& hello = envelope.hello();
    const bool again = learner && learner->incarnation == hello.incarnation();
    std::string reason = check_hello(hello, wire::ROLE_LEARNER);
    if (reason.empty()) reason = check_learner_free(hello.peer_id(), rid);
    if (reason.empty() && !learner && learners_.size() >= kMaxLearners)
      reason = "too many learners (" + std::to_string(kMaxLearners) + ")";
    if (reason.empty()) {
      if (state_.finished_by && *state_.finished_by != hello.incarnation()) {
        log_->info("learner '{}' (incarnation {:x}) connected after the run finished: the run goes on, and inserts "
                   "are rate-limited again", printable(hello.peer_id()), hello.incarnation());
        state_.finished_by.reset();
      }
      LearnerRecord& l = learners_[rid];
      // A new incarnation starts with nothing queued: serve() drops the old one's requests without counting them.
      if (!again) l.queued = 0;
      l.peer_id = hello.peer_id();
      l.incarnation = hello.incarnation();
      l.last_seen = now;
      log_->log(again ? spdlog::level::debug : spdlog::level::info, "learner '{}' (incarnation {:x}) connected",
                printable(hello.peer_id()), hello.incarnation());
    } else {
      refuse(Refusal::kIncompatible, "learner", rid, reason);
    }
    reply_hello(learner_side_, rid, reason);
    return;
  }
  if (!learner) {
    refuse(Refusal::kNoHello, "learner", rid, "a message before an accepted Hello");
    reply_hello(learner_side_, rid, std::string(wire::kSendHelloFirst));
    return;
  }
  if (envelope.has_sample_request()) {
    on_sample_request(rid, *learner, envelope.sample_request());
    return;
  }
  if (envelope.has_run_finished()) {
    on_run_finished(rid, *learner, envelope.run_finished());
    return;
  }
  const std::string error = "the learner socket does not take " + body_name(envelope);
  refuse(Refusal::kWrongBody, "learner", rid, error);
  refuse_request(rid, 0, error);
}

void ReplayServer::on_sample_request(const std::string& rid, LearnerRecord& learner, const wire::SampleRequest& req) {
  const uint32_t batch = req.batch_size();
  if (batch == 0 || batch > max_batch_) {
    const std::string error = "batch_size " + std::to_string(batch) + " is not in [1, " + std::to_string(max_batch_) +
                              "] (the bound is 2 x the rate limiter's error buffer, and the message size limit)";
    refuse(Refusal::kBadRequest, "learner", rid, error);
    refuse_request(rid, req.request_id(), error);
    return;
  }
  if (learner.queued >= config_.max_queued) {
    const std::string error = "more than " + std::to_string(config_.max_queued) + " sample requests in flight";
    refuse(Refusal::kQueueFull, "learner", rid, error);
    refuse_request(rid, req.request_id(), error);
    return;
  }
  requests_.push_back({.routing_id = rid, .incarnation = learner.incarnation, .request_id = req.request_id(),
                       .batch_size = static_cast<int>(batch)});
  ++learner.queued;
}

// The requests the finished learner left queued are dropped: served, they would count as sampled by nobody, and
// a resumed run's limiter would start that far behind. A snapshot is owed at once, so that a replay killed after
// the end and restored still knows it.
void ReplayServer::on_run_finished(const std::string& rid, LearnerRecord& learner, const wire::RunFinished& done) {
  std::erase_if(requests_, [&](const QueuedRequest& r) { return r.routing_id == rid; });
  learner.queued = 0;
  if (!state_.finished_by) {
    log_->info("learner '{}' finished the run at {} updates and {} fleet env steps: inserts are no longer held, and "
               "actors are told to stop", printable(learner.peer_id), done.learner_updates(), done.env_steps());
    snapshot_owed_ = true;
  }
  state_.finished_by = learner.incarnation;
  wire::Envelope echo;
  *echo.mutable_run_finished() = done;
  send(learner_side_, rid, echo);
}

std::string ReplayServer::check_hello(const wire::Hello& hello, wire::Role role) const {
  if (std::string reason = wire::incompatibility(mine_, hello); !reason.empty()) return reason;
  if (hello.role() != role)
    return "role differs: peer has '" + wire::Role_Name(hello.role()) + "', this socket serves '" +
           wire::Role_Name(role) + "'";
  if (hello.peer_id().empty() || hello.peer_id().size() > kMaxPeerIdBytes)
    return "peer_id must be 1 to " + std::to_string(kMaxPeerIdBytes) + " bytes, got " +
           std::to_string(hello.peer_id().size());
  return {};
}

// Two processes under one peer_id would interleave two streams as one actor's (the same seed's, as often as not):
// the second is refused while the first is connected, with a reason clients take as "retry" (a restarted actor's
// predecessor may not have been noticed gone yet; a lost machine's connection lasts until its heartbeat fails).
std::string ReplayServer::check_peer_id_free(const std::string& peer_id, const std::string& rid) {
  const std::string* other = state_.actors.holder_of(peer_id, rid);
  if (!other) return "";
  ActorRecord& holder = *state_.actors.find(*other);
  if (!connected(actor_side_, *other)) {
    holder.accepted = false;  // gone (a killed actor): its counters stay until it is forgotten
    return "";
  }
  return in_use(peer_id, "actor", holder.incarnation, "give each actor its own --actor-id");
}

// A ROUTER knows whether a routing id has a connection only when sending to it with ZMQ_ROUTER_MANDATORY; the
// probe is the HelloReply its holder already had, which a client in session ignores.
bool ReplayServer::connected(Side& side, const std::string& rid) {
  side.socket.set(zmq::sockopt::router_mandatory, 1);
  bool up = true;
  try {
    reply_hello(side, rid, "");  // a full queue (nothing sent) still means connected
  } catch (const zmq::error_t& e) {
    up = e.num() != EHOSTUNREACH;
  }
  side.socket.set(zmq::sockopt::router_mandatory, 0);
  return up;
}

// A restarted learner comes back under a new routing id: its predecessor's record goes once its connection is seen
// gone (at the new one's Hello, or at a later one), and with it the requests queued under it (serve() drops those
// of a forgotten learner unanswered). While it is connected, the newcomer is refused for now: two learners of one
// run would each train on half its samples.
std::string ReplayServer::check_learner_free(const std::string& peer_id, const std::string& rid) {
  std::erase_if(learners_, [&](const auto& entry) {
    return entry.first != rid && entry.second.peer_id == peer_id && !connected(learner_side_, entry.first);
  });
  for (const auto& [other, record] : learners_)
    if (other != rid && record.peer_id == peer_id)
      return in_use(peer_id, "learner", record.incarnation, "one learner per replay");
  return "";
}

void ReplayServer::reply_hello(Side& side, const std::string& rid, const std::string& reason) {
  wire::Envelope envelope;
  wire::HelloReply* reply = envelope.mutable_hello_reply();
  reply->set_accepted(reason.empty());
  reply->set_reason(reason);
  *reply->mutable_server() = mine_;
  reply->set_run_finished(run_finished());
  reply->set_samples_per_insert(state_.limiter.config().samples_per_insert);
  reply->set_max_sample_batch(static_cast<uint32_t>(max_batch_));
  if (reason.empty()) fill_owed(side, rid, reply);
  send(side, rid, envelope);
}

// Held inserts and queued requests are answered in order, each once: what is not listed here was answered.
void ReplayServer::fill_owed(const Side& side, const std::string& rid, wire::HelloReply* reply) {
  if (&side == &actor_side_) {
    const ActorRecord* actor = state_.actors.find(rid);
    if (!actor) return;
    reply->set_last_sequence(actor->last_sequence);
    for (const HeldInsert& h : held_)
      if (h.routing_id == rid && h.incarnation == actor->incarnation) reply->add_unanswered(h.meta.sequence());
    return;
  }
  const auto it = learners_.find(rid);
  if (it == learners_.end()) return;
  for (const QueuedRequest& q : requests_)
    if (q.routing_id == rid && q.incarnation == it->second.incarnation) reply->add_unanswered(q.request_id);
}

void ReplayServer::send(Side& side, const std::string& rid, const wire::Envelope& envelope) {
  wire::send_to(side.socket, rid, envelope, zmq::send_flags::dontwait);
  side.unread = true;  // sending may have taken in the socket's pending activity, which its ZMQ_FD then never shows
}

void ReplayServer::make_progress(Clock::time_point now) {
  for (bool moved = true; moved;) {
    moved = false;
    if (!held_.empty() && may_insert()) {
      HeldInsert h = std::move(held_.front());
      held_.pop_front();
      held_bytes_ -= h.bytes;
      ActorRecord* actor = state_.actors.find(h.routing_id);  // never forgotten while it has batches held
      --actor->held;
      // A batch from an earlier incarnation is dropped unacknowledged: the process that sent it is gone.
      if (actor->incarnation == h.incarnation) store(h.routing_id, *actor, h.meta, h.batch, /*held=*/true);
      moved = true;
    }
    if (!requests_.empty() && state_.limiter.can_sample(state_.buffer.size(), requests_.front().batch_size)) {
      const QueuedRequest request = std::move(requests_.front());
      requests_.pop_front();
      serve(request, now);
      moved = true;
    }
  }
  account_wait(!held_.empty(), inserts_held_since_, state_.insert_wait_s, now);
  account_wait(!requests_.empty(), requests_held_since_, state_.sample_wait_s, now);
}

bool ReplayServer::may_insert() const { return run_finished() || state_.limiter.can_insert(state_.buffer.size()); }

void ReplayServer::store(const std::string& rid, ActorRecord& actor, const wire::Transitions& meta,
                         const TransitionBatch& batch, bool held) {
  const int64_t before = state_.buffer.total_added();
  store_batch(state_, actor, meta, batch);
  // Journaled before the ack: an acknowledged batch outlives this process.
  if (journal_)
    if (const std::string error = journal_->append(rid, actor.peer_id, actor.incarnation, before, meta, batch);
        !error.empty())
      journal_failed(error);
  ack(rid, meta.sequence(), {}, held);
}

void ReplayServer::serve(const QueuedRequest& request, Clock::time_point now) {
  const auto it = learners_.find(request.routing_id);
  // Requests from an earlier incarnation of a learner are dropped: the process that sent them is gone.
  if (it == learners_.end() || it->second.incarnation != request.incarnation) return;
  --it->second.queued;
  state_.buffer.gather(sampler_.sample(state_.buffer.size(), request.batch_size), &sampled_);
  state_.limiter.sampled(request.batch_size);
  state_.sampled += static_cast<uint64_t>(request.batch_size);
  wire::SampleReply* reply = sample_reply_.mutable_sample_reply();
  reply->set_request_id(request.request_id);
  wire::encode(sampled_, reply);
  fill_stats(reply->mutable_stats(), now);
  send(learner_side_, request.routing_id, sample_reply_);
}

void ReplayServer::fill_stats(wire::ReplayStats* stats, Clock::time_point now) {
  stats->Clear();
  stats->set_size(static_cast<uint64_t>(state_.buffer.size()));
  stats->set_capacity(static_cast<uint64_t>(state_.buffer.capacity()));
  stats->set_inserted(static_cast<uint64_t>(state_.buffer.total_added()));
  stats->set_sampled(state_.sampled);
  stats->set_refused_messages(state_.refusals.total);
  stats->set_insert_wait_s(state_.insert_wait_s + open_wait(inserts_held_since_, now));
  stats->set_sample_wait_s(state_.sample_wait_s + open_wait(requests_held_since_, now));
  stats->set_lost_batches(state_.actors.lost_batches());
  state_.actors.report(stats, now);
}

void ReplayServer::refuse(Refusal reason, const char* socket, const std::string& rid, const std::string& detail) {
  state_.refusals.add(reason);
  warnings_.warn(static_cast<size_t>(reason), std::string("refused ") + name(reason) + " message from " + socket +
                                                  " '" + printable(rid) + "': " + detail);
}

void ReplayServer::ack(const std::string& rid, uint64_t sequence, const std::string& error, bool held) {
  wire::InsertAck* a = ack_.mutable_insert_ack();
  a->set_sequence(sequence);
  a->set_accepted(error.empty());
  a->set_error(error);
  a->set_held(held);
  a->set_run_finished(run_finished());
  send(actor_side_, rid, ack_);
}

void ReplayServer::refuse_request(const std::string& rid, uint64_t request_id, const std::string& error) {
  wire::Envelope envelope;
  wire::SampleReply* reply = envelope.mutable_sample_reply();
  reply->set_request_id(request_id);
  reply->set_error(error);
  send(learner_side_, rid, envelope);
}

void ReplayServer::periodic(Clock::time_point now) {
  if (now >= next_tick_) {
    next_tick_ = now + kTickEvery;
    warnings_.tick();
    state_.actors.forget_idle(now);
    std::erase_if(learners_, [&](const auto& entry) {
      return entry.second.queued == 0 && now - entry.second.last_seen > kForgetLearnersAfter;
    });
  }
  if (now >= next_status_) {
    next_status_ = now + kStatusEvery;
    log_->info("size {}/{}, inserted {}, sampled {}, held {} inserts and {} requests, {} actors, {} learners, "
               "refused {}, lost batches {}{}",
               state_.buffer.size(), state_.buffer.capacity(), state_.buffer.total_added(), state_.sampled,
               held_.size(), requests_.size(), state_.actors.size(), learners_.size(), state_.refusals.total,
               state_.actors.lost_batches(), run_finished() ? "; the run is finished" : "");
  }
  if (auto outcome = background_.poll()) record_snapshot(*outcome, background_covers_);
  if (config_.snapshot_path.empty()) return;
  if (config_.snapshot_every_s > 0 && now >= next_snapshot_) {
    next_snapshot_ = now + duration(config_.snapshot_every_s);
    // One still being written makes this one wait for the next interval.
    if (!background_.running()) start_background_snapshot();
  }
  if (snapshot_owed_ && !background_.running()) start_background_snapshot();
}

void ReplayServer::start_background_snapshot() {
  snapshot_owed_ = false;
  const uint64_t covered = rotate_journal();
  try {
    background_.start(config_.snapshot_path, state_);
    background_covers_ = covered;
    return;
  } catch (const std::runtime_error& e) {
    log_->warn("{}; writing it on the serving thread instead", e.what());
  }
  record_snapshot(write_snapshot_here(), covered);
}

uint64_t ReplayServer::rotate_journal() {
  if (!journal_) return 0;
  std::string error;
  const uint64_t closed = journal_->rotate(&error);
  if (!error.empty()) journal_failed(error);
  return closed;
}

void ReplayServer::journal_failed(const std::string& error) {
  ++journal_failures_;
  log_->error("the journal failed: {}; until the next snapshot, a replay that died would lose the batches it stores",
              error);
}

SnapshotOutcome ReplayServer::write_snapshot_here() {
  const auto start = Clock::now();
  SnapshotOutcome outcome{.transitions = state_.buffer.size()};
  try {
    write_snapshot(config_.snapshot_path, state_);
  } catch (const std::exception& e) {
    outcome.error = e.what();
  }
  outcome.seconds = seconds(Clock::now() - start);
  return outcome;
}

// A failed background snapshot (a full disk) is worth a loud log line, not the replay's life; the final one's error
// is thrown before it gets here.
void ReplayServer::record_snapshot(const SnapshotOutcome& outcome, uint64_t covered) {
  if (!outcome.error.empty()) {
    ++failed_snapshots_;
    log_->error("background snapshot failed: {}", outcome.error);
  } else {
    ++snapshots_;
    last_snapshot_s_ = outcome.seconds;
    if (journal_) journal_->drop_through(covered);
    log_->info("snapshot of {} transitions written to {} in {:.2f} s", outcome.transitions, config_.snapshot_path,
               outcome.seconds);
  }
  publish_stats(Clock::now());
}

void ReplayServer::snapshot() {
  if (config_.snapshot_path.empty()) return;
  background_.cancel();  // older than this one, which would otherwise race it for the file
  const uint64_t covered = rotate_journal();
  const SnapshotOutcome outcome = write_snapshot_here();
  if (!outcome.error.empty()) throw std::runtime_error(outcome.error);
  record_snapshot(outcome, covered);
}

void ReplayServer::publish_stats(Clock::time_point now) {
  std::lock_guard lock(stats_mutex_);
  published_ = ReplayServerStats{
      .size = state_.buffer.size(),
      .capacity = state_.buffer.capacity(),
      .inserted = state_.buffer.total_added(),
      .sampled = state_.sampled,
      .refusals = state_.refusals,
      .insert_wait_s = state_.insert_wait_s + open_wait(inserts_held_since_, now),
      .sample_wait_s = state_.sample_wait_s + open_wait(requests_held_since_, now),
      .lost_batches = state_.actors.lost_batches(),
      .actors = state_.actors.size(),
      .learners = learners_.size(),
      .held_inserts = held_.size(),
      .queued_requests = requests_.size(),
      .snapshots = snapshots_,
      .failed_snapshots = failed_snapshots_,
      .journal_failures = journal_failures_,
      .last_snapshot_s = last_snapshot_s_,
      .snapshot_running = background_.running(),
      .run_finished = run_finished(),
  };
}

ReplayServerStats ReplayServer::stats() const {
  std::lock_guard lock(stats_mutex_);
  return published_;
}

}  // namespace es
