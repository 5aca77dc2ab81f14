// The replay server over real ZeroMQ sockets: the server runs on a thread, the tests are its actors and learners
// (DEALER sockets on ephemeral loopback ports).

#include "replay/replay_server.h"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <optional>
#include <sstream>
#include <thread>

#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/ostream_sink.h>

#include "actor/replay_sink.h"
#include "replay/snapshot.h"
#include "tests/common/temp_dir.h"
#include "tests/replay/test_util.h"

namespace es {
namespace {

using namespace std::chrono_literals;
using test::numbered;

constexpr int kObs = 3, kAct = 2;

ReplayServerConfig config(int64_t min_size = 1, double samples_per_insert = 1, double error_buffer = 1e6,
                          int64_t capacity = 1000) {
  ReplayServerConfig c;
  c.actor_bind = c.learner_bind = "tcp://127.0.0.1:*";
  c.shape = {.env_id = "Test-v0", .obs_dim = kObs, .act_dim = kAct, .capacity = capacity,
             .limiter = {.min_size_to_sample = min_size, .samples_per_insert = samples_per_insert,
                         .error_buffer = error_buffer}};
  c.algo = "td3";
  c.seed = 1;
  return c;
}

std::shared_ptr<spdlog::logger> quiet_logger() {
  return std::make_shared<spdlog::logger>("replay-test", std::make_shared<spdlog::sinks::null_sink_mt>());
}

class RunningServer {
 public:
  explicit RunningServer(ReplayServerConfig c, std::shared_ptr<spdlog::logger> log = quiet_logger())
      : server_(std::move(c), std::move(log)), thread_([this] { server_.run(stop_); }) {}
  ~RunningServer() { stop(); }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  ReplayServer& operator*() { return server_; }
  ReplayServer* operator->() { return &server_; }

 private:
  ReplayServer server_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// One peer: a DEALER socket with the routing id an es-actor would set.
class Peer {
 public:
  Peer(zmq::context_t& context, const std::string& endpoint, const std::string& routing_id = {})
      : socket_(context, zmq::socket_type::dealer) {
    wire::configure(socket_);
    if (!routing_id.empty()) socket_.set(zmq::sockopt::routing_id, routing_id);
    socket_.connect(endpoint);
  }
  void send(const wire::Envelope& envelope) { ASSERT_TRUE(wire::send(socket_, envelope)); }
  void send_frames(const std::vector<std::string>& frames) {
    for (size_t i = 0; i < frames.size(); ++i)
      socket_.send(zmq::buffer(frames[i]), i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  }
  std::optional<wire::Envelope> receive(std::chrono::milliseconds timeout = 3s) {
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    if (zmq::poll(&item, 1, timeout) == 0) return std::nullopt;
    auto msg = wire::receive(socket_, /*router=*/false);
    if (!msg || !msg->error.empty()) return std::nullopt;
    return msg->envelope;
  }
  // The next message, which must have the given body.
  wire::HelloReply hello_reply() { return next(&wire::Envelope::has_hello_reply).hello_reply(); }
  wire::InsertAck ack() { return next(&wire::Envelope::has_insert_ack).insert_ack(); }
  wire::SampleReply sample_reply() { return next(&wire::Envelope::has_sample_reply).sample_reply(); }
  wire::RunFinished run_finished() { return next(&wire::Envelope::has_run_finished).run_finished(); }

 private:
  wire::Envelope next(bool (wire::Envelope::*has)() const) {
    auto e = receive();
    if (!e) throw std::runtime_error("no reply within the timeout");
    if (!((*e).*has)()) throw std::runtime_error("unexpected reply: " + e->ShortDebugString());
    return *e;
  }
  zmq::socket_t socket_;
};

wire::Envelope hello(wire::Role role, const std::string& peer_id, uint64_t incarnation = 1,
                     const std::string& env_id = "Test-v0", int obs_dim = kObs, int act_dim = kAct) {
  wire::Envelope e;
  *e.mutable_hello() = wire::make_hello(
      {.role = role, .peer_id = peer_id, .env_id = env_id, .obs_dim = obs_dim, .act_dim = act_dim, .algo = "td3"},
      incarnation);
  return e;
}

wire::Envelope transitions(uint64_t sequence, const TransitionBatch& batch) {
  wire::Envelope e;
  wire::Transitions* t = e.mutable_transitions();
  wire::encode(batch, t);
  t->set_sequence(sequence);
  t->set_env_steps(static_cast<uint64_t>(batch.size()) * sequence);
  return e;
}

wire::Envelope sample_request(uint64_t request_id, uint32_t batch_size) {
  wire::Envelope e;
  e.mutable_sample_request()->set_request_id(request_id);
  e.mutable_sample_request()->set_batch_size(batch_size);
  return e;
}

// Waits (bounded) until the server's published stats satisfy pred.
template <typename Pred>
bool eventually(const ReplayServer& server, Pred pred, std::chrono::milliseconds timeout = 3s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred(server.stats())) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred(server.stats());
}

struct Connected {
  zmq::context_t context{1};
  RunningServer server;
  Peer actor, learner;
  explicit Connected(ReplayServerConfig c)
      : server(std::move(c)),
        actor(context, server->actor_endpoint(), "actor-0"),
        learner(context, server->learner_endpoint(), "learner-0") {
    actor.send(hello(wire::ROLE_ACTOR, "actor-0"));
    EXPECT_TRUE(actor.hello_reply().accepted());
    learner.send(hello(wire::ROLE_LEARNER, "learner-0"));
    EXPECT_TRUE(learner.hello_reply().accepted());
  }
};

TEST(ReplayServer, AcceptsACompatibleHandshakeAndNamesItself) {
  zmq::context_t context(1);
  RunningServer server(config());
  Peer actor(context, server->actor_endpoint(), "actor-0");
  actor.send(hello(wire::ROLE_ACTOR, "actor-0"));
  const wire::HelloReply reply = actor.hello_reply();
  EXPECT_TRUE(reply.accepted()) << reply.reason();
  EXPECT_EQ(reply.server().role(), wire::ROLE_REPLAY);
  EXPECT_EQ(reply.server().env_id(), "Test-v0");
  EXPECT_EQ(reply.server().obs_dim(), 3u);
  EXPECT_EQ(reply.server().protocol_version(), static_cast<uint32_t>(wire::PROTOCOL_VERSION));
}

TEST(ReplayServer, RefusesMismatchedHandshakesNamingTheField) {
  zmq::context_t context(1);
  RunningServer server(config());
  Peer actor(context, server->actor_endpoint(), "actor-0");
  auto expect_refused = [&](wire::Envelope e, const std::string& field) {
    actor.send(e);
    const wire::HelloReply reply = actor.hello_reply();
    EXPECT_FALSE(reply.accepted());
    EXPECT_NE(reply.reason().find(field), std::string::npos) << reply.reason();
  };
  expect_refused(hello(wire::ROLE_ACTOR, "actor-0", 1, "Other-v0"), "env differs");
  expect_refused(hello(wire::ROLE_ACTOR, "actor-0", 1, "Test-v0", 4), "obs_dim differs");
  expect_refused(hello(wire::ROLE_ACTOR, "actor-0", 1, "Test-v0", kObs, 1), "act_dim differs");
  wire::Envelope future = hello(wire::ROLE_ACTOR, "actor-0");
  future.mutable_hello()->set_protocol_version(wire::PROTOCOL_VERSION + 1);
  expect_refused(future, "protocol version differs");
  wire::Envelope sac = hello(wire::ROLE_ACTOR, "actor-0");
  sac.mutable_hello()->set_algo("sac");
  expect_refused(sac, "algo differs");
  expect_refused(hello(wire::ROLE_LEARNER, "actor-0"), "role differs");
  expect_refused(hello(wire::ROLE_ACTOR, ""), "peer_id");
  EXPECT_TRUE(eventually(*server, [](const ReplayServerStats& s) { return s.refusals[Refusal::kIncompatible] == 7; }));
  // None of them was accepted: Transitions are still told to say Hello first.
  actor.send(transitions(1, numbered(0, 2)));
  EXPECT_EQ(actor.hello_reply().reason(), "send Hello first");
}

TEST(ReplayServer, StoresTransitionsAndAcksThemInOrder) {
  Connected c(config());
  for (int s = 1; s <= 5; ++s) c.actor.send(transitions(s, numbered(10 * s, 10)));
  for (int s = 1; s <= 5; ++s) {
    const wire::InsertAck ack = c.actor.ack();
    EXPECT_EQ(ack.sequence(), static_cast<uint64_t>(s));
    EXPECT_TRUE(ack.accepted()) << ack.error();
  }
  EXPECT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.size == 50 && s.inserted == 50; }));
}

TEST(ReplayServer, SampleRepliesHaveTheRightShapesAndStoredContent) {
  Connected c(config());
  c.actor.send(transitions(1, numbered(0, 20)));
  ASSERT_TRUE(c.actor.ack().accepted());
  c.learner.send(sample_request(7, 64));
  const wire::SampleReply reply = c.learner.sample_reply();
  EXPECT_EQ(reply.request_id(), 7u);
  EXPECT_TRUE(reply.error().empty()) << reply.error();
  ASSERT_EQ(reply.count(), 64u);
  EXPECT_EQ(reply.obs().size(), 64u * kObs * sizeof(float));
  EXPECT_EQ(reply.terminated().size(), 64u);
  TransitionBatch batch;
  ASSERT_EQ(wire::decode(reply, kObs, kAct, &batch), "");
  for (int i = 0; i < 64; ++i) {
    const float id = batch.obs(0, i);
    ASSERT_TRUE(id >= 0 && id < 20 && id == std::floor(id)) << id;
    EXPECT_EQ(batch.obs(2, i), id);
    EXPECT_EQ(batch.action(1, i), -id);
    EXPECT_EQ(batch.reward(i), 10 * id);
    EXPECT_EQ(batch.next_obs(0, i), id + 0.5f);
    EXPECT_EQ(batch.terminated(i), static_cast<int>(id) % 3 == 0 ? 1.0f : 0.0f);
  }
  const wire::ReplayStats& stats = reply.stats();
  EXPECT_EQ(stats.size(), 20u);
  EXPECT_EQ(stats.capacity(), 1000u);
  EXPECT_EQ(stats.inserted(), 20u);
  EXPECT_EQ(stats.sampled(), 64u);
  ASSERT_EQ(stats.actors_size(), 1);
  EXPECT_EQ(stats.actors(0).peer_id(), "actor-0");
  EXPECT_EQ(stats.actors(0).transitions(), 20u);
  EXPECT_EQ(stats.actors(0).env_steps(), 20u);
}

TEST(ReplayServer, AnswersPipelinedRequestsInOrder) {
  Connected c(config());
  c.actor.send(transitions(1, numbered(0, 10)));
  ASSERT_TRUE(c.actor.ack().accepted());
  for (uint64_t id = 100; id < 120; ++id) c.learner.send(sample_request(id, 8 + static_cast<uint32_t>(id % 4)));
  for (uint64_t id = 100; id < 120; ++id) {
    const wire::SampleReply reply = c.learner.sample_reply();
    EXPECT_EQ(reply.request_id(), id);
    EXPECT_EQ(reply.count(), 8 + id % 4);
  }
}

// Says Hello as this learner until it is accepted (a predecessor's connection closes asynchronously), for up to 1 s.
bool hello_until_accepted(Peer& learner, const std::string& peer_id, uint64_t incarnation) {
  for (int i = 0; i < 100; ++i) {
    learner.send(hello(wire::ROLE_LEARNER, peer_id, incarnation));
    const wire::HelloReply reply = learner.hello_reply();
    if (reply.accepted()) return true;
    EXPECT_EQ(reply.reason().rfind(wire::kPeerIdInUse, 0), 0u) << reply.reason();
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

// A restarted es-learner comes back under a new routing id (wire::routing_id): the requests its predecessor
// queued are dropped once its connection is gone, not served to nobody out of the sampling budget.
TEST(ReplayServer, ALearnerBackUnderANewRoutingIdDropsItsPredecessorsRequests) {
  zmq::context_t context(1);
  ReplayServerConfig cfg = config(/*min_size=*/20);
  RunningServer server(cfg);
  Peer actor(context, server->actor_endpoint(), "actor-0/1");
  actor.send(hello(wire::ROLE_ACTOR, "actor-0"));
  ASSERT_TRUE(actor.hello_reply().accepted());
  auto before = std::make_unique<Peer>(context, server->learner_endpoint(), "learner/1");
  before->send(hello(wire::ROLE_LEARNER, "learner", 1));
  ASSERT_TRUE(before->hello_reply().accepted());
  for (uint64_t id = 1; id <= 4; ++id) before->send(sample_request(id, 8));
  ASSERT_TRUE(eventually(*server, [](const ReplayServerStats& st) { return st.queued_requests == 4; }));
  before.reset();
  Peer after(context, server->learner_endpoint(), "learner/2");
  ASSERT_TRUE(hello_until_accepted(after, "learner", 2)) << "the departed learner was never forgotten";
  for (uint64_t id = 11; id <= 13; ++id) after.send(sample_request(id, 8));
  actor.send(transitions(1, numbered(0, 20)));
  ASSERT_TRUE(actor.ack().accepted());
  for (uint64_t id = 11; id <= 13; ++id) EXPECT_EQ(after.sample_reply().request_id(), id);
  EXPECT_TRUE(eventually(*server, [](const ReplayServerStats& st) { return st.queued_requests == 0; }));
  EXPECT_EQ(server->stats().sampled, 8u * 3) << "the departed learner's requests were served";
  EXPECT_EQ(server->stats().learners, 1u);
}

// Two learners on one replay (two es-learner runs given its endpoint) would each train on half its samples: the
// second is refused, for now, while the first is connected, and the first is served on.
TEST(ReplayServer, RefusesASecondLearnerWhileTheFirstIsConnected) {
  zmq::context_t context(1);
  RunningServer server(config());
  Peer actor(context, server->actor_endpoint(), "actor-0/1");
  actor.send(hello(wire::ROLE_ACTOR, "actor-0"));
  ASSERT_TRUE(actor.hello_reply().accepted());
  actor.send(transitions(1, numbered(0, 10)));
  ASSERT_TRUE(actor.ack().accepted());
  auto first = std::make_unique<Peer>(context, server->learner_endpoint(), "learner/1");
  first->send(hello(wire::ROLE_LEARNER, "learner", 1));
  ASSERT_TRUE(first->hello_reply().accepted());
  Peer second(context, server->learner_endpoint(), "learner/2");
  second.send(hello(wire::ROLE_LEARNER, "learner", 2));
  const wire::HelloReply refused = second.hello_reply();
  EXPECT_FALSE(refused.accepted());
  EXPECT_EQ(refused.reason().rfind(wire::kPeerIdInUse, 0), 0u) << refused.reason();
  EXPECT_NE(refused.reason().find("'learner' is held by another connected learner (incarnation 1): one learner per "
                                  "replay"),
            std::string::npos)
      << refused.reason();
  EXPECT_TRUE(first->hello_reply().accepted()) << "the probe of its connection: the HelloReply it had";
  first->send(sample_request(1, 4));
  EXPECT_EQ(first->sample_reply().count(), 4u) << "the holder is served on";
  EXPECT_EQ(server->stats().learners, 1u);
  EXPECT_TRUE(
      eventually(*server, [](const ReplayServerStats& st) { return st.refusals[Refusal::kIncompatible] == 1; }));

  first.reset();  // its process is gone: the connection closes
  ASSERT_TRUE(hello_until_accepted(second, "learner", 2)) << "the peer_id stayed held after its holder was gone";
  second.send(sample_request(2, 4));
  EXPECT_EQ(second.sample_reply().count(), 4u);
}

TEST(ReplayServer, ARestartedLearnerStartsWithAnEmptyRequestQueue) {
  ReplayServerConfig cfg = config(/*min_size=*/20);
  cfg.max_queued = 4;
  Connected c(std::move(cfg));
  // Incarnation 1 fills its queue below the min size, then the learner restarts under the same routing id.
  for (uint64_t id = 1; id <= 4; ++id) c.learner.send(sample_request(id, 8));
  EXPECT_FALSE(c.learner.receive(100ms));
  c.learner.send(hello(wire::ROLE_LEARNER, "learner-0", /*incarnation=*/2));
  ASSERT_TRUE(c.learner.hello_reply().accepted());
  for (uint64_t id = 11; id <= 14; ++id) c.learner.send(sample_request(id, 8));
  c.actor.send(transitions(1, numbered(0, 20)));
  ASSERT_TRUE(c.actor.ack().accepted());
  // Only the new incarnation's requests are answered, and none is refused as over the queue limit.
  for (uint64_t id = 11; id <= 14; ++id) {
    const wire::SampleReply reply = c.learner.sample_reply();
    EXPECT_EQ(reply.request_id(), id);
    EXPECT_TRUE(reply.error().empty()) << reply.error();
  }
}

TEST(ReplayServer, HoldsSamplesUntilTheMinSizeThenKeepsTheRatio) {
  // min 100, 1 sample per insert, error buffer 64: offset 100, min_diff 36, max_diff 164.
  Connected c(config(/*min_size=*/100, /*samples_per_insert=*/1, /*error_buffer=*/64));
  for (uint64_t id = 1; id <= 3; ++id) c.learner.send(sample_request(id, 32));
  EXPECT_FALSE(c.learner.receive(100ms)) << "nothing may be sampled below the min size";
  for (int s = 1; s <= 9; ++s) c.actor.send(transitions(s, numbered(10 * s, 10)));
  for (int s = 1; s <= 9; ++s) ASSERT_TRUE(c.actor.ack().accepted());
  EXPECT_FALSE(c.learner.receive(100ms)) << "90 stored, still below 100";
  c.actor.send(transitions(10, numbered(100, 10)));  // diff = 100
  ASSERT_TRUE(c.actor.ack().accepted());
  // 100 - 32 = 68 >= 36 and 68 - 32 = 36 >= 36: two batches; a third would leave 4 < 36.
  EXPECT_EQ(c.learner.sample_reply().request_id(), 1u);
  EXPECT_EQ(c.learner.sample_reply().request_id(), 2u);
  EXPECT_FALSE(c.learner.receive(100ms)) << "the third batch must wait for 32 more inserts";
  c.actor.send(transitions(11, numbered(200, 32)));  // diff 36 + 32 = 68
  ASSERT_TRUE(c.actor.ack().accepted());
  EXPECT_EQ(c.learner.sample_reply().request_id(), 3u);
  // Now the actor runs ahead: inserts are allowed while diff <= 164, so from diff 36 batches of 40 land at
  // 36, 76, 116, 156 and the fifth (at 196) is held: its ack waits for the learner.
  for (int s = 12; s <= 16; ++s) c.actor.send(transitions(s, numbered(300 + 40 * s, 40)));
  for (int s = 12; s <= 15; ++s) {
    const wire::InsertAck ack = c.actor.ack();
    EXPECT_EQ(ack.sequence(), static_cast<uint64_t>(s));
    EXPECT_FALSE(ack.held());
  }
  EXPECT_FALSE(c.actor.receive(150ms)) << "the fifth insert must be held by the limiter";
  EXPECT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.held_inserts == 1; }));
  c.learner.send(sample_request(4, 32));  // diff 196 - 32 = 164: the held insert may land
  EXPECT_EQ(c.learner.sample_reply().request_id(), 4u);
  const wire::InsertAck held = c.actor.ack();
  EXPECT_EQ(held.sequence(), 16u);
  EXPECT_TRUE(held.accepted());
  EXPECT_TRUE(held.held()) << "its ack says the limiter held it";
  const ReplayServerStats s = c.server->stats();
  EXPECT_GT(s.insert_wait_s, 0.1);
  EXPECT_GT(s.sample_wait_s, 0.1);
}

wire::Envelope run_finished(uint64_t updates, uint64_t env_steps) {
  wire::Envelope e;
  e.mutable_run_finished()->set_learner_updates(updates);
  e.mutable_run_finished()->set_env_steps(env_steps);
  return e;
}

TEST(ReplayServer, AtTheEndOfARunHeldInsertsLandAndActorsAreToldToStopUntilALearnerOfAnotherIncarnationSaysHello) {
  // 1 sample per insert, error buffer 16: inserts land while diff <= 17, so from 0 batches of 8 land at 0, 8, 16.
  Connected c(config(/*min_size=*/1, /*samples_per_insert=*/1, /*error_buffer=*/16));
  for (int s = 1; s <= 4; ++s) c.actor.send(transitions(s, numbered(8 * s, 8)));
  for (int s = 1; s <= 3; ++s) {
    const wire::InsertAck ack = c.actor.ack();
    EXPECT_TRUE(ack.accepted());
    EXPECT_FALSE(ack.run_finished());
  }
  ASSERT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.held_inserts == 1; }));
  EXPECT_FALSE(c.server->stats().run_finished);

  c.learner.send(run_finished(7, 24));
  const wire::RunFinished echo = c.learner.run_finished();
  EXPECT_EQ(echo.learner_updates(), 7u) << "the answer is the message taken in";
  EXPECT_EQ(echo.env_steps(), 24u);
  const wire::InsertAck landed = c.actor.ack();
  EXPECT_EQ(landed.sequence(), 4u);
  EXPECT_TRUE(landed.accepted());
  EXPECT_TRUE(landed.held());
  EXPECT_TRUE(landed.run_finished()) << "its ack tells the actor to stop";
  for (int s = 5; s <= 7; ++s) c.actor.send(transitions(s, numbered(8 * s, 8)));  // far past the limiter's window
  for (int s = 5; s <= 7; ++s) {
    const wire::InsertAck ack = c.actor.ack();
    EXPECT_TRUE(ack.accepted());
    EXPECT_FALSE(ack.held()) << "no learner will sample: nothing is held";
    EXPECT_TRUE(ack.run_finished());
  }
  EXPECT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.inserted == 56 && s.run_finished; }));
  Peer late(c.context, c.server->actor_endpoint(), "actor-1");
  late.send(hello(wire::ROLE_ACTOR, "actor-1"));
  const wire::HelloReply late_reply = late.hello_reply();
  EXPECT_TRUE(late_reply.accepted());
  EXPECT_TRUE(late_reply.run_finished()) << "an actor that joins now has nothing to do";

  c.learner.send(hello(wire::ROLE_LEARNER, "learner-0", 1));  // the same learner again, after a silence
  EXPECT_TRUE(c.learner.hello_reply().accepted());
  c.actor.send(transitions(8, numbered(64, 8)));
  EXPECT_TRUE(c.actor.ack().run_finished()) << "the learner that finished is no resumed run";

  c.learner.send(hello(wire::ROLE_LEARNER, "learner-0", 2));  // resumed (here under the same routing id)
  EXPECT_TRUE(c.learner.hello_reply().accepted());
  c.actor.send(transitions(9, numbered(72, 8)));
  EXPECT_FALSE(c.actor.receive(150ms)) << "a resumed run's limiter holds the insert again";
  EXPECT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.held_inserts == 1 && !s.run_finished; }));
}

// The run's end is state: a snapshot is written as soon as a learner finishes (here with no periodic ones), and
// a replay killed after it and restored goes on telling its actors to stop, until a resumed run says Hello.
TEST(ReplayServer, ARunsEndIsSnapshottedAtOnceAndSurvivesARestore) {
  const test::TempDir scratch("es_replay_run_end");
  ReplayServerConfig c = config(/*min_size=*/1, /*samples_per_insert=*/1, /*error_buffer=*/16);
  c.snapshot_path = (scratch.path() / "replay.snap").string();
  c.snapshot_every_s = 0;
  {
    Connected first(c);
    first.actor.send(transitions(1, numbered(0, 8)));
    ASSERT_TRUE(first.actor.ack().accepted());
    first.learner.send(run_finished(5, 8));
    first.learner.run_finished();
    ASSERT_TRUE(eventually(*first.server, [](const ReplayServerStats& s) { return s.snapshots == 1; }))
        << "the end is snapshotted without waiting for a period or a stop";
    first.server.stop();  // and no final snapshot: a death
  }
  c.restore = true;
  zmq::context_t context(1);
  RunningServer second(c);
  EXPECT_TRUE(second->stats().run_finished);
  Peer actor(context, second->actor_endpoint(), "actor-0");
  actor.send(hello(wire::ROLE_ACTOR, "actor-0", 2));
  EXPECT_TRUE(actor.hello_reply().run_finished()) << "a restarted actor is told at once that it has nothing to do";
  for (int s = 1; s <= 4; ++s) actor.send(transitions(s, numbered(8 * s, 8)));  // past the limiter's window
  for (int s = 1; s <= 4; ++s) {
    const wire::InsertAck ack = actor.ack();
    EXPECT_FALSE(ack.held()) << "no learner will sample: nothing is held";
    EXPECT_TRUE(ack.run_finished());
  }
  Peer learner(context, second->learner_endpoint(), "learner-0");
  learner.send(hello(wire::ROLE_LEARNER, "learner-0", 1));  // the learner that finished, waiting on its echo
  EXPECT_TRUE(learner.hello_reply().accepted());
  EXPECT_TRUE(second->stats().run_finished) << "the learner that finished is no resumed run";
  learner.send(hello(wire::ROLE_LEARNER, "learner-0", 3));  // resumed
  EXPECT_TRUE(learner.hello_reply().accepted());
  actor.send(transitions(5, numbered(40, 8)));
  EXPECT_FALSE(actor.receive(150ms)) << "a resumed run's limiter holds the insert again";
  EXPECT_TRUE(eventually(*second, [](const ReplayServerStats& s) { return s.held_inserts == 1 && !s.run_finished; }));
}

TEST(ReplayServer, TheRequestsAFinishedLearnerLeftQueuedAreDroppedNotSampled) {
  Connected c(config(/*min_size=*/100));
  for (uint64_t id = 1; id <= 3; ++id) c.learner.send(sample_request(id, 32));
  ASSERT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.queued_requests == 3; }));
  c.learner.send(run_finished(0, 0));
  c.learner.run_finished();
  EXPECT_TRUE(
      eventually(*c.server, [](const ReplayServerStats& s) { return s.run_finished && s.queued_requests == 0; }));
  c.actor.send(transitions(1, numbered(0, 200)));  // above the min size: the requests would be served now
  EXPECT_TRUE(c.actor.ack().accepted());
  EXPECT_FALSE(c.learner.receive(150ms)) << "no reply to a learner that finished";
  EXPECT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.inserted == 200; }));
  EXPECT_EQ(c.server->stats().sampled, 0u) << "nothing was sampled for nobody";
}

// A connection cut (a pause past the heartbeat timeout, a network fault) loses the replies sent while it was down;
// the peer's next Hello, on a new connection under the same routing id, is told what is still owed.
TEST(ReplayServer, AHelloAfterACutConnectionSaysWhichBatchesAreStillHeldAndTheNewestReceived) {
  // Inserts land while diff <= 17: batches of 8 land at 0, 8, 16; the 4th and 5th are held.
  Connected c(config(/*min_size=*/1, /*samples_per_insert=*/1, /*error_buffer=*/16));
  auto cut = std::make_unique<Peer>(c.context, c.server->actor_endpoint(), "actor-1/1");
  cut->send(hello(wire::ROLE_ACTOR, "actor-1", 1));
  ASSERT_TRUE(cut->hello_reply().accepted());
  for (int s = 1; s <= 5; ++s) cut->send(transitions(s, numbered(8 * s, 8)));
  for (int s = 1; s <= 3; ++s) ASSERT_TRUE(cut->ack().accepted());
  ASSERT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.held_inserts == 2; }));
  cut.reset();  // its connection goes
  c.learner.send(sample_request(1, 8));  // batch 4 lands: its ack has no connection to go to
  ASSERT_TRUE(c.learner.sample_reply().error().empty());
  ASSERT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.held_inserts == 1; }));

  Peer back(c.context, c.server->actor_endpoint(), "actor-1/1");
  back.send(hello(wire::ROLE_ACTOR, "actor-1", 1));  // the same process, on a new connection
  const wire::HelloReply reply = back.hello_reply();
  ASSERT_TRUE(reply.accepted());
  EXPECT_EQ(reply.last_sequence(), 5u);
  ASSERT_EQ(reply.unanswered_size(), 1);
  EXPECT_EQ(reply.unanswered(0), 5u) << "batch 4 was answered (its ack lost); 5 is still held";
  c.learner.send(sample_request(2, 8));
  ASSERT_TRUE(c.learner.sample_reply().error().empty());
  const wire::InsertAck ack = back.ack();
  EXPECT_EQ(ack.sequence(), 5u) << "what is still owed goes to the new connection";
  EXPECT_TRUE(ack.accepted());
}

TEST(ReplayServer, AHelloAfterACutConnectionSaysWhichSampleRequestsAreStillQueued) {
  // min 100, error buffer 16: from diff 100 a sample of 8 is allowed while diff - 8 >= 84, so two of three are served.
  Connected c(config(/*min_size=*/100, /*samples_per_insert=*/1, /*error_buffer=*/16));
  auto cut = std::make_unique<Peer>(c.context, c.server->learner_endpoint(), "learner-1/1");
  cut->send(hello(wire::ROLE_LEARNER, "learner-1", 1));
  ASSERT_TRUE(cut->hello_reply().accepted());
  for (uint64_t id = 1; id <= 3; ++id) cut->send(sample_request(id, 8));
  ASSERT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.queued_requests == 3; }));
  cut.reset();
  c.actor.send(transitions(1, numbered(0, 100)));  // requests 1 and 2 are served, their replies lost
  ASSERT_TRUE(c.actor.ack().accepted());
  ASSERT_TRUE(eventually(*c.server, [](const ReplayServerStats& s) { return s.queued_requests == 1; }));

  Peer back(c.context, c.server->learner_endpoint(), "learner-1/1");
  back.send(hello(wire::ROLE_LEARNER, "learner-1", 1));
  const wire::HelloReply reply = back.hello_reply();
  ASSERT_TRUE(reply.accepted());
  ASSERT_EQ(reply.unanswered_size(), 1);
  EXPECT_EQ(reply.unanswered(0), 3u) << "1 and 2 were answered (their replies lost); 3 is still queued";
  c.actor.send(transitions(2, numbered(100, 8)));  // diff 92: request 3 may be served
  ASSERT_TRUE(c.actor.ack().accepted());
  EXPECT_EQ(back.sample_reply().request_id(), 3u) << "what is still owed goes to the new connection";
}

TEST(ReplayServer, AnActorsDrainEndsInItsTimeWithItsReplayGone) {
  zmq::context_t context(1);
  std::optional<RunningServer> server(std::in_place, config());
  const std::atomic<bool> stop{false};
  ReplaySink sink(context, (*server)->actor_endpoint(),
                  {.role = wire::ROLE_ACTOR, .peer_id = "actor-0", .env_id = "Test-v0", .obs_dim = kObs,
                   .act_dim = kAct, .algo = "td3"},
                  {.window = 4}, quiet_logger(), stop);
  sink.connect();
  sink.add(numbered(0, 8));
  ASSERT_EQ(sink.packed(), 8) << "a whole window packs it";
  server.reset();  // its sockets close
  std::this_thread::sleep_for(200ms);
  const auto start = std::chrono::steady_clock::now();
  sink.drain(0.5);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0)
      << "the drain must not wait for a replay that is gone";
  EXPECT_EQ(sink.counters().dropped, 1) << "the message found no replay to go to";
  EXPECT_EQ(sink.packed(), 0);
}

// A replay whose limiter (1 sample per insert, error buffer 16) lets an insert land while diff <= 17, a learner
// connected to it, and an actor's ReplaySink with the given options, connected; stop() is the sink's.
class LimitedReplay {
 public:
  explicit LimitedReplay(ReplaySinkOptions options)
      : server_(config(/*min_size=*/1, /*samples_per_insert=*/1, /*error_buffer=*/16)),
        learner_(context_, server_->learner_endpoint(), "learner-0"),
        sink_(context_, server_->actor_endpoint(),
              {.role = wire::ROLE_ACTOR, .peer_id = "actor-0", .env_id = "Test-v0", .obs_dim = kObs, .act_dim = kAct,
               .algo = "td3"},
              options, quiet_logger(), stop_) {
    learner_.send(hello(wire::ROLE_LEARNER, "learner-0"));
    EXPECT_TRUE(learner_.hello_reply().accepted());
    sink_.connect();
  }
  ReplaySink& sink() { return sink_; }
  ReplayServer& server() { return *server_; }
  std::atomic<bool>& stop() { return stop_; }
  // `times` requests for `batch` transitions in flight at once, then their replies.
  void sample(uint32_t batch, int times = 1) {
    for (int i = 0; i < times; ++i) learner_.send(sample_request(request_++, batch));
    for (int i = 0; i < times; ++i) EXPECT_TRUE(learner_.sample_reply().error().empty());
  }

 private:
  zmq::context_t context_{1};
  RunningServer server_;
  Peer learner_;
  std::atomic<bool> stop_{false};
  ReplaySink sink_;
  uint64_t request_ = 1;
};

TEST(ReplayServer, AnActorsWindowNarrowsToOneBatchWhileTheLimiterHoldsItAndWidensAsAcksComeBackUnheld) {
  // A sample of 8 is allowed while diff >= -7.
  LimitedReplay replay({.window = 4, .max_transitions_per_message = 8});
  ReplaySink& sink = replay.sink();
  for (int i = 0; i < 7; ++i) sink.add(numbered(8 * i, 8));  // 3 stored at once (diff 24), the next 4 held
  ASSERT_TRUE(eventually(replay.server(), [](const ReplayServerStats& s) { return s.held_inserts == 4; }));
  EXPECT_EQ(sink.window(), 4) << "acks of batches stored at once leave the window whole";
  replay.sample(8, 4);  // each sample lets one held batch land
  sink.drain(3.0);
  EXPECT_EQ(sink.counters().acked, 7);
  EXPECT_EQ(sink.window(), 1) << "acks of held batches narrow it to one";
  replay.sample(8, 3);  // diff 0: the next three inserts land at once
  for (int i = 7; i < 10; ++i) sink.add(numbered(8 * i, 8));
  sink.drain(3.0);
  EXPECT_EQ(sink.counters().acked, 10);
  EXPECT_EQ(sink.window(), 4) << "each ack of a batch stored at once widens it by one";
  EXPECT_EQ(replay.server().stats().held_inserts, 0u);
}

TEST(ReplayServer, AnActorWaitingForRoomBeforeActingWaitsForTheHeldBatchesAckAndNotOnceStopped) {
  LimitedReplay replay({.window = 1, .stop_grace_s = 5});
  ReplaySink& sink = replay.sink();
  for (int i = 0; i < 4; ++i) sink.add(numbered(8 * i, 8));  // 3 land at once (diff 24), the 4th is held
  ASSERT_TRUE(eventually(replay.server(), [](const ReplayServerStats& s) { return s.held_inserts == 1; }));
  const auto timed_wait = [&] {
    const auto start = std::chrono::steady_clock::now();
    sink.wait_for_room();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  replay.stop() = true;
  EXPECT_LT(timed_wait(), 0.5) << "once stopped it does not wait (the grace is for batches already gathered)";
  EXPECT_EQ(sink.in_flight(), 1);
  replay.stop() = false;

  std::thread sampler([&] {
    std::this_thread::sleep_for(300ms);
    replay.sample(8);  // diff 24 - 8 = 16: the held batch lands
  });
  EXPECT_GT(timed_wait(), 0.2) << "with the window full it waits for the ack";
  sampler.join();
  EXPECT_EQ(sink.in_flight(), 0);
  EXPECT_EQ(sink.counters().acked, 4);
  EXPECT_GT(sink.counters().ack_wait_s, 0.2);
  EXPECT_LT(timed_wait(), 0.05) << "with room it returns at once";
}

TEST(ReplayServer, AnActorsDrainCountsTheMessagesStillUnacknowledgedWhenItEnds) {
  LimitedReplay replay({.window = 4, .max_transitions_per_message = 8});
  ReplaySink& sink = replay.sink();
  for (int i = 0; i < 4; ++i) sink.add(numbered(8 * i, 8));  // 3 land at once (diff 24), the 4th is held
  ASSERT_TRUE(eventually(replay.server(), [](const ReplayServerStats& s) { return s.held_inserts == 1; }));
  sink.drain(0.3);
  EXPECT_EQ(sink.counters().acked, 3);
  EXPECT_EQ(sink.counters().unconfirmed, 1) << "the held message's ack had not come";
  EXPECT_EQ(sink.counters().dropped, 0) << "it was sent";
  replay.sample(8);  // the held batch lands
  sink.drain(3.0);
  EXPECT_EQ(sink.counters().acked, 4);
  EXPECT_EQ(sink.counters().unconfirmed, 0) << "a drain that gets every ack leaves nothing unconfirmed";
}

// An actor's ReplaySink packing batches of 8 into messages of up to 16 under the limited replay, and a learner
// sampling 16 at a time.
class PackingActor : public LimitedReplay {
 public:
  explicit PackingActor(int window) : LimitedReplay({.window = window, .max_transitions_per_message = 16}) {}
  void add() {
    sink().add(numbered(next_, 8));
    next_ += 8;
  }
  void sample() { LimitedReplay::sample(16); }
  // Lets the one held message land, once it is held (a sample arriving first would let it land unheld); true
  // when the replay has stored `inserted_after` transitions then.
  bool release(int64_t inserted_after) {
    if (!eventually(server(), [](const ReplayServerStats& s) { return s.held_inserts == 1; })) return false;
    sample();
    return eventually(server(), [&](const ReplayServerStats& s) { return s.inserted == inserted_after; });
  }

 private:
  int64_t next_ = 0;
};

TEST(ReplayServer, AnActorPacksBatchesIntoMessagesOnlyWhileItsWindowIsWhole) {
  PackingActor actor(/*window=*/2);  // batches: so a message holds 2 of them
  ReplaySink& sink = actor.sink();
  for (int i = 0; i < 6; ++i) actor.add();  // 3 messages of 2 batches: 2 land at once (diff 32), the 3rd is held
  EXPECT_EQ(sink.counters().sent, 3);
  ASSERT_TRUE(actor.release(48));
  actor.add();
  EXPECT_EQ(sink.packed(), 8) << "no ack read so far says held";
  actor.add();  // the 4th message, held; ack 3 (held), read to make room, narrows the window to one batch
  EXPECT_EQ(sink.counters().sent, 4);
  EXPECT_EQ(sink.window(), 1);
  ASSERT_TRUE(actor.release(64));
  actor.add();
  EXPECT_EQ(sink.counters().sent, 5) << "with a window of one batch, each batch goes at once";
  EXPECT_EQ(sink.packed(), 0);
  ASSERT_TRUE(actor.release(72));
  actor.add();  // held too
  ASSERT_TRUE(actor.release(80));
  actor.sample();  // diff 0: the next batches land at once
  actor.add();
  actor.add();  // alone too (it was not packed), but ack 7, read to make room, is unheld and makes the window whole
  EXPECT_EQ(sink.counters().sent, 8);
  EXPECT_EQ(sink.window(), 2);
  actor.add();
  EXPECT_EQ(sink.packed(), 8) << "with the window whole again, batches are packed";
  sink.drain(3.0);  // sends it: it lands at once (diff 16)
  EXPECT_EQ(sink.counters().acked, 9);
  EXPECT_EQ(actor.server().stats().refusals.total, 0u);
}

TEST(ReplayServer, AStoppedActorGoesOnSendingItsLastBatchesForItsGraceAndGivesUpAtOnceWithout) {
  zmq::context_t context(1);
  RunningServer server(config());
  std::atomic<bool> stop{false};
  const auto sink = [&](const std::string& id, double grace) {
    return std::make_unique<ReplaySink>(
        context, server->actor_endpoint(),
        wire::Identity{.role = wire::ROLE_ACTOR, .peer_id = id, .env_id = "Test-v0", .obs_dim = kObs,
                       .act_dim = kAct, .algo = "td3"},
        ReplaySinkOptions{.window = 2, .max_transitions_per_message = 8, .stop_grace_s = grace}, quiet_logger(),
        stop);
  };
  const auto impatient = sink("actor-0", 0), patient = sink("actor-1", 3.0);
  impatient->connect();
  patient->connect();
  stop = true;
  // One batch per message: the first two fill the window, and the third waits for an ack of them.
  for (ReplaySink* s : {impatient.get(), patient.get()}) {
    for (int i = 0; i < 3; ++i) s->add(numbered(8 * i, 8));
    s->drain(3.0);
  }
  EXPECT_EQ(impatient->counters().sent, 2);
  EXPECT_EQ(impatient->counters().dropped, 1) << "without a grace, a stopped sink waits for no room";
  EXPECT_EQ(patient->counters().sent, 3);
  EXPECT_EQ(patient->counters().dropped, 0);
  EXPECT_EQ(patient->counters().acked, 3) << "within its grace, a stopped sink waits for room and for acks";
  EXPECT_EQ(patient->counters().transitions_acked, 24);
  EXPECT_TRUE(eventually(*server, [](const ReplayServerStats& st) { return st.inserted == 40; }));
}

TEST(ReplayServer, RefusesBadInputCountsItAndKeepsServingAWellFormedActor) {
  zmq::context_t context(1);
  RunningServer server(config());
  Peer good(context, server->actor_endpoint(), "good");
  Peer bad(context, server->actor_endpoint(), "bad");
  Peer stranger(context, server->actor_endpoint(), "stranger");
  Peer learner(context, server->learner_endpoint(), "learner");
  good.send(hello(wire::ROLE_ACTOR, "good"));
  ASSERT_TRUE(good.hello_reply().accepted());
  bad.send(hello(wire::ROLE_ACTOR, "bad"));
  ASSERT_TRUE(bad.hello_reply().accepted());
  learner.send(hello(wire::ROLE_LEARNER, "learner"));
  ASSERT_TRUE(learner.hello_reply().accepted());

  uint64_t good_sequence = 0;
  auto good_batch = [&] {
    ++good_sequence;
    good.send(transitions(good_sequence, numbered(static_cast<int>(good_sequence), 4)));
    const wire::InsertAck ack = good.ack();
    EXPECT_EQ(ack.sequence(), good_sequence);
    EXPECT_TRUE(ack.accepted()) << ack.error();
  };
  uint64_t bad_sequence = 0;
  // Sends a malformed Transitions from the known bad actor and expects its refusal naming the problem.
  auto expect_bad = [&](const std::function<void(wire::Transitions*)>& spoil, const std::string& needle) {
    wire::Envelope e = transitions(++bad_sequence, numbered(0, 4));
    spoil(e.mutable_transitions());
    bad.send(e);
    const wire::InsertAck ack = bad.ack();
    EXPECT_FALSE(ack.accepted());
    EXPECT_EQ(ack.sequence(), bad_sequence);
    EXPECT_NE(ack.error().find(needle), std::string::npos) << ack.error();
    good_batch();
  };

  good_batch();
  // Random bytes from a peer that never said Hello: refused, counted, not answered.
  Rng rng(5);
  std::string garbage(1000, '\0');
  for (auto& ch : garbage) ch = static_cast<char>(rng.below(256));
  stranger.send_frames({garbage});
  good_batch();
  // A known actor's messages that do not parse are answered with an InsertAck for sequence 0.
  const std::string valid = wire::serialize(transitions(99, numbered(0, 4)));
  bad.send_frames({valid.substr(0, valid.size() / 2)});
  EXPECT_FALSE(bad.ack().accepted());
  good_batch();
  bad.send_frames({std::string(wire::kMaxMessageBytes + 1, 'x')});
  EXPECT_NE(bad.ack().error().find("exceeds"), std::string::npos);
  good_batch();
  bad.send_frames({valid, valid});  // 3 frames at the ROUTER
  EXPECT_NE(bad.ack().error().find("frame"), std::string::npos);
  good_batch();
  expect_bad([](wire::Transitions* t) { t->mutable_obs()->resize(4 * 4 * sizeof(float)); }, "obs has 64 bytes");
  expect_bad([](wire::Transitions* t) {
    const float nan = std::nanf("");
    t->mutable_reward()->replace(4, sizeof nan, reinterpret_cast<const char*>(&nan), sizeof nan);
  }, "not finite");
  expect_bad([](wire::Transitions* t) { (*t->mutable_terminated())[2] = 2; }, "is not 0 or 1");
  expect_bad([](wire::Transitions* t) {
    t->set_count(0);
    t->clear_obs(), t->clear_action(), t->clear_reward(), t->clear_next_obs(), t->clear_terminated(),
        t->clear_truncated();
  }, "count 0");
  // A duplicate sequence.
  wire::Envelope again = transitions(1, numbered(0, 4));
  good.send(again);
  const wire::InsertAck stale = good.ack();
  EXPECT_FALSE(stale.accepted());
  EXPECT_NE(stale.error().find("duplicate"), std::string::npos) << stale.error();
  good_batch();
  // Transitions before Hello.
  stranger.send(transitions(1, numbered(0, 4)));
  EXPECT_EQ(stranger.hello_reply().reason(), "send Hello first");
  good_batch();
  // A body the socket does not take, on either socket.
  bad.send(sample_request(1, 4));
  EXPECT_NE(bad.ack().error().find("sample_request"), std::string::npos);
  learner.send(transitions(1, numbered(0, 4)));
  EXPECT_NE(learner.sample_reply().error().find("transitions"), std::string::npos);
  // A SampleRequest for nothing, or for more than the limiter's window allows.
  learner.send(sample_request(42, 0));
  wire::SampleReply refused = learner.sample_reply();
  EXPECT_EQ(refused.request_id(), 42u);
  EXPECT_EQ(refused.count(), 0u);
  EXPECT_NE(refused.error().find("batch_size 0"), std::string::npos) << refused.error();
  learner.send(sample_request(43, 3'000'000));
  EXPECT_NE(learner.sample_reply().error().find("batch_size 3000000"), std::string::npos);
  good_batch();
  // And the learner is still served from the good actor's data.
  learner.send(sample_request(44, 16));
  EXPECT_EQ(learner.sample_reply().count(), 16u);

  ASSERT_TRUE(eventually(*server, [](const ReplayServerStats& st) { return st.sampled == 16; }));
  const ReplayServerStats s = server->stats();
  EXPECT_EQ(s.size, 4 * static_cast<int64_t>(good_sequence));
  EXPECT_EQ(s.refusals[Refusal::kUnparsable], 2u);  // the stranger's garbage and the truncated message
  EXPECT_EQ(s.refusals[Refusal::kOversized], 1u);
  EXPECT_EQ(s.refusals[Refusal::kFraming], 1u);
  EXPECT_EQ(s.refusals[Refusal::kBadBatch], 4u);
  EXPECT_EQ(s.refusals[Refusal::kOutOfOrder], 1u);
  EXPECT_EQ(s.refusals[Refusal::kNoHello], 1u);
  EXPECT_EQ(s.refusals[Refusal::kWrongBody], 2u);
  EXPECT_EQ(s.refusals[Refusal::kBadRequest], 2u);
  EXPECT_EQ(s.refusals.total, 14u);
  EXPECT_EQ(s.lost_batches, 0u) << "refused batches consumed their sequence numbers: no gaps";
}

TEST(ReplayServer, AFloodOfGarbageIsLoggedAtALimitedRate) {
  auto lines = std::make_shared<std::ostringstream>();
  auto log = std::make_shared<spdlog::logger>("flood", std::make_shared<spdlog::sinks::ostream_sink_mt>(*lines));
  zmq::context_t context(1);
  RunningServer server(config(), log);
  Peer stranger(context, server->actor_endpoint(), "stranger");
  for (int i = 0; i < 500; ++i) stranger.send_frames({"garbage"});
  EXPECT_TRUE(eventually(*server, [](const ReplayServerStats& s) { return s.refusals.total == 500; }));
  server.stop();
  const std::string text = lines->str();
  const auto count = std::count(text.begin(), text.end(), '\n');
  EXPECT_LT(count, 10) << text;
  EXPECT_NE(text.find("stranger"), std::string::npos) << "the log names the peer";
}

TEST(ReplayServer, CountsGapsResetsOnANewIncarnationAndReportsEpisodesOnce) {
  Connected c(config());
  c.actor.send(transitions(1, numbered(0, 4)));
  ASSERT_TRUE(c.actor.ack().accepted());
  wire::Envelope late = transitions(5, numbered(4, 4));  // 2, 3 and 4 never arrived
  late.mutable_transitions()->add_episodes()->set_episode_return(123);
  c.actor.send(late);
  ASSERT_TRUE(c.actor.ack().accepted());
  c.learner.send(sample_request(1, 4));
  const wire::ReplayStats first = c.learner.sample_reply().stats();
  EXPECT_EQ(first.lost_batches(), 3u);
  ASSERT_EQ(first.actors_size(), 1);
  EXPECT_EQ(first.actors(0).lost_batches(), 3u);
  ASSERT_EQ(first.actors(0).recent_episodes_size(), 1);
  EXPECT_EQ(first.actors(0).recent_episodes(0).episode_return(), 123);
  c.learner.send(sample_request(2, 4));
  EXPECT_EQ(c.learner.sample_reply().stats().actors(0).recent_episodes_size(), 0) << "each episode once";
  // The actor restarts (new incarnation): its sequence starts again at 1.
  c.actor.send(hello(wire::ROLE_ACTOR, "actor-0", 2));
  ASSERT_TRUE(c.actor.hello_reply().accepted());
  c.actor.send(transitions(1, numbered(8, 4)));
  EXPECT_TRUE(c.actor.ack().accepted());
}

// Two processes under one --actor-id: the second is refused, for now, while the first is connected (the refusal
// says so, and the first is served on), and accepted once the first's connection is gone.
TEST(ReplayServer, RefusesAPeerIdAnotherConnectedActorHoldsUntilItsConnectionIsGone) {
  zmq::context_t context(1);
  RunningServer server(config());
  auto first = std::make_unique<Peer>(context, server->actor_endpoint(), "actor-0/1");
  first->send(hello(wire::ROLE_ACTOR, "actor-0", 1));
  ASSERT_TRUE(first->hello_reply().accepted());
  Peer second(context, server->actor_endpoint(), "actor-0/2");
  second.send(hello(wire::ROLE_ACTOR, "actor-0", 2));
  const wire::HelloReply refused = second.hello_reply();
  EXPECT_FALSE(refused.accepted());
  EXPECT_EQ(refused.reason().rfind(wire::kPeerIdInUse, 0), 0u) << refused.reason();
  EXPECT_NE(refused.reason().find("'actor-0' is held by another connected actor (incarnation 1)"), std::string::npos)
      << refused.reason();
  EXPECT_TRUE(first->hello_reply().accepted()) << "the probe of its connection: the HelloReply it had";
  first->send(transitions(1, numbered(0, 10)));
  EXPECT_TRUE(first->ack().accepted()) << "the holder is served on";
  EXPECT_TRUE(
      eventually(*server, [](const ReplayServerStats& st) { return st.refusals[Refusal::kIncompatible] == 1; }));

  first.reset();  // its process is gone: the connection closes
  bool accepted = false;
  for (int i = 0; i < 100 && !accepted; ++i) {
    second.send(hello(wire::ROLE_ACTOR, "actor-0", 2));
    accepted = second.hello_reply().accepted();
    if (!accepted) std::this_thread::sleep_for(10ms);
  }
  EXPECT_TRUE(accepted) << "the peer_id stayed held after its holder's connection closed";
  second.send(transitions(1, numbered(10, 10)));
  EXPECT_TRUE(second.ack().accepted());
  EXPECT_TRUE(eventually(*server, [](const ReplayServerStats& st) { return st.size == 20; }));
}

TEST(ReplayServer, RestartsFromASnapshotWithTheSameTransitionsAndCountsWhatWasLost) {
  const test::TempDir scratch("es_replay_server_test");
  const std::filesystem::path& dir = scratch.path();
  ReplayServerConfig c = config();
  c.snapshot_path = (dir / "replay.snap").string();
  {
    Connected first(c);
    for (int s = 1; s <= 6; ++s) first.actor.send(transitions(s, numbered(10 * s, 10)));
    for (int s = 1; s <= 6; ++s) ASSERT_TRUE(first.actor.ack().accepted());
    first.learner.send(sample_request(1, 8));
    first.learner.sample_reply();
    first.server.stop();
    first.server->snapshot();
    EXPECT_EQ(first.server->stats().snapshots, 1u);
  }
  c.restore = true;
  zmq::context_t context(1);
  RunningServer second(c);
  const ReplayServerStats s = second->stats();
  EXPECT_EQ(s.size, 60);
  EXPECT_EQ(s.inserted, 60);
  EXPECT_EQ(s.sampled, 8u);
  // The actor carries on with its next sequence, as after any replay restart: first it is told to say Hello.
  Peer actor(context, second->actor_endpoint(), "actor-0");
  actor.send(transitions(9, numbered(90, 10)));
  EXPECT_EQ(actor.hello_reply().reason(), "send Hello first");
  actor.send(hello(wire::ROLE_ACTOR, "actor-0", 1));
  ASSERT_TRUE(actor.hello_reply().accepted());
  actor.send(transitions(10, numbered(100, 10)));
  EXPECT_TRUE(actor.ack().accepted());
  // The snapshot remembered sequence 6, so 7, 8 (never sent here) and 9 (refused before the Hello) are lost.
  EXPECT_TRUE(eventually(*second, [](const ReplayServerStats& st) { return st.size == 70 && st.lost_batches == 3; }));
}

// A config whose snapshots go to dir (the caller's scratch directory), periodically every every_s seconds.
ReplayServerConfig snapshotting_config(const std::filesystem::path& dir, double every_s) {
  ReplayServerConfig c = config();
  c.snapshot_path = (dir / "replay.snap").string();
  c.snapshot_every_s = every_s;
  return c;
}

// Periodic snapshots are written by a child from the state at its fork, while the server goes on answering. Here
// the child is held at its first step (its .tmp is a FIFO nobody reads), and the server stores and samples on.
TEST(ReplayServer, AnswersWhileAPeriodicSnapshotIsWrittenAndItsFinalOneStopsIt) {
  const test::TempDir scratch("es_replay_background");
  const std::filesystem::path& dir = scratch.path();
  const ReplayServerConfig c = snapshotting_config(dir, 0.05);
  ASSERT_EQ(::mkfifo((c.snapshot_path + ".tmp").c_str(), 0600), 0);
  Connected s(c);
  for (int q = 1; q <= 3; ++q) s.actor.send(transitions(q, numbered(10 * q, 10)));
  for (int q = 1; q <= 3; ++q) ASSERT_TRUE(s.actor.ack().accepted());
  ASSERT_TRUE(eventually(*s.server, [](const ReplayServerStats& st) { return st.snapshot_running; }));
  s.actor.send(transitions(4, numbered(40, 10)));
  EXPECT_TRUE(s.actor.ack().accepted());
  s.learner.send(sample_request(1, 8));
  EXPECT_EQ(s.learner.sample_reply().count(), 8u);
  EXPECT_TRUE(eventually(*s.server, [](const ReplayServerStats& st) { return st.size == 40; }));
  ReplayServerStats st = s.server->stats();
  EXPECT_TRUE(st.snapshot_running);
  EXPECT_EQ(st.snapshots, 0u);

  std::filesystem::remove(c.snapshot_path + ".tmp");  // the held child keeps waiting on the unlinked FIFO
  s.server.stop();
  s.server->snapshot();  // stops the held child, then writes here
  st = s.server->stats();
  EXPECT_FALSE(st.snapshot_running);
  EXPECT_EQ(st.snapshots, 1u);
  EXPECT_EQ(st.failed_snapshots, 0u);
  EXPECT_EQ(read_snapshot(c.snapshot_path, c.shape).buffer.size(), 40);
}

TEST(ReplayServer, APeriodicSnapshotHoldsTheStoredTransitionsAndAFailedOneIsLoggedAndCounted) {
  const test::TempDir scratch("es_replay_periodic");
  const std::filesystem::path& dir = scratch.path();
  const ReplayServerConfig c = snapshotting_config(dir, 0.05);
  std::ostringstream log_text;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(log_text);
  auto log = std::make_shared<spdlog::logger>("replay-test", sink);
  zmq::context_t context(1);
  RunningServer server(c, log);
  Peer actor(context, server->actor_endpoint(), "actor-0");
  actor.send(hello(wire::ROLE_ACTOR, "actor-0"));
  ASSERT_TRUE(actor.hello_reply().accepted());
  for (int q = 1; q <= 3; ++q) actor.send(transitions(q, numbered(10 * q, 10)));
  for (int q = 1; q <= 3; ++q) ASSERT_TRUE(actor.ack().accepted());
  // Published stats may lag one snapshot, and one may have begun before the 30 were stored: three more are past it.
  const uint64_t before = server->stats().snapshots;
  ASSERT_TRUE(eventually(*server, [&](const ReplayServerStats& st) { return st.snapshots >= before + 3; }, 10s));
  EXPECT_EQ(read_snapshot(c.snapshot_path, c.shape).buffer.size(), 30) << "a snapshot begun after the 30 were stored";

  // The next snapshots cannot open their file. A child may be writing in it meanwhile, so it can take tries.
  std::error_code ec;
  for (int i = 0; i < 1000 && std::filesystem::exists(dir); ++i) std::filesystem::remove_all(dir, ec);
  ASSERT_FALSE(std::filesystem::exists(dir)) << ec.message();
  ASSERT_TRUE(eventually(*server, [](const ReplayServerStats& st) { return st.failed_snapshots >= 1; }, 10s));
  actor.send(transitions(4, numbered(40, 10)));
  EXPECT_TRUE(actor.ack().accepted()) << "the replay serves on after a failed snapshot";
  server.stop();
  // Which step fails depends on where the child was when its directory went: opening, syncing or renaming.
  EXPECT_NE(log_text.str().find("background snapshot failed: " + c.snapshot_path + ": "), std::string::npos)
      << log_text.str();
}

// A replay that dies (here: stopped with no final snapshot, which leaves its files as a kill -9 would) loses none
// of the batches it acknowledged: the journal holds them, with the actors' sequences.
TEST(ReplayServer, ARestoreAfterADeathWithoutASnapshotHasEveryAcknowledgedBatchFromTheJournal) {
  const test::TempDir scratch("es_replay_journal");
  const std::filesystem::path& dir = scratch.path();
  ReplayServerConfig c = snapshotting_config(dir, 0);
  {
    Connected first(c);
    for (int q = 1; q <= 3; ++q) first.actor.send(transitions(q, numbered(10 * q, 10)));
    for (int q = 1; q <= 3; ++q) ASSERT_TRUE(first.actor.ack().accepted());
  }  // dies: no snapshot
  ASSERT_FALSE(std::filesystem::exists(c.snapshot_path));
  c.restore = true;
  {
    zmq::context_t context(1);
    RunningServer second(c);
    EXPECT_EQ(second->stats().size, 30);
    EXPECT_EQ(second->stats().inserted, 30);
    Peer actor(context, second->actor_endpoint(), "actor-0");
    actor.send(hello(wire::ROLE_ACTOR, "actor-0", 1));
    ASSERT_TRUE(actor.hello_reply().accepted());
    actor.send(transitions(5, numbered(50, 10)));  // 4 was lost on its way
    EXPECT_TRUE(actor.ack().accepted());
    EXPECT_TRUE(eventually(*second, [](const ReplayServerStats& st) { return st.size == 40 && st.lost_batches == 1; }))
        << "the journal kept the actor's sequence";
    second.stop();
    second->snapshot();  // the final one holds it all; the journal before it goes
  }
  EXPECT_EQ(read_snapshot(c.snapshot_path, c.shape).buffer.size(), 40);
  {
    RunningServer third(c);
    EXPECT_EQ(third->stats().size, 40) << "the snapshot, and nothing twice from the journal";
  }
  // A replay started afresh on the path sets aside the snapshot and journal it does not restore: a later restore
  // would take them for its own.
  c.restore = false;
  {
    Connected fresh(c);
    EXPECT_EQ(journal_segments(c.snapshot_path + ".journal").size(), 1u);
    EXPECT_FALSE(std::filesystem::exists(c.snapshot_path));
    EXPECT_EQ(read_snapshot(c.snapshot_path + ".before", c.shape).buffer.size(), 40);
    fresh.actor.send(transitions(1, numbered(0, 10)));
    ASSERT_TRUE(fresh.actor.ack().accepted());
  }  // dies
  c.restore = true;
  RunningServer fourth(c);
  EXPECT_EQ(fourth->stats().size, 10) << "the fresh replay's journal, not the earlier replay's snapshot";
  fourth.stop();
}

// Samples are not journaled: a restore books the journal's inserts as sampled at the ratio, within the limiter's
// tolerance, instead of owing the learner every sample since the last snapshot again (a burst of extra updates).
TEST(ReplayServer, ARestoreFromTheJournalLeavesTheLimiterWithinItsTolerance) {
  const test::TempDir scratch("es_replay_journal3");
  const std::filesystem::path& dir = scratch.path();
  ReplayServerConfig c = snapshotting_config(dir, 0);
  {
    Connected first(c);  // a tolerance of 1e6: nothing is held
    for (int q = 1; q <= 3; ++q) first.actor.send(transitions(q, numbered(10 * q, 10)));
    for (int q = 1; q <= 3; ++q) ASSERT_TRUE(first.actor.ack().accepted());
  }  // dies, its 30 inserts unsampled
  c.restore = true;
  c.shape.limiter.error_buffer = 5;  // sampling may lead inserts by 4 at most (min size 1, 1 sample per insert)
  zmq::context_t context(1);
  RunningServer second(c);
  ASSERT_EQ(second->stats().size, 30);
  Peer learner(context, second->learner_endpoint(), "learner/1");
  learner.send(hello(wire::ROLE_LEARNER, "learner", 1));
  ASSERT_TRUE(learner.hello_reply().accepted());
  for (uint64_t id = 1; id <= 4; ++id) learner.send(sample_request(id, 8));
  EXPECT_EQ(learner.sample_reply().request_id(), 1u);
  EXPECT_FALSE(learner.receive(200ms)) << "the learner was owed the journal's 30 samples";
}

// The batches stored after a periodic snapshot are in the journal's later segments: the snapshot and the journal
// after it give every acknowledged batch, each once. Here the snapshots after the first ones never finish (their
// .tmp is a FIFO nobody reads), so the snapshot file holds 30 and the journal the 20 after.
TEST(ReplayServer, ARestoreGetsThePeriodicSnapshotAndTheBatchesJournaledAfterIt) {
  const test::TempDir scratch("es_replay_journal2");
  const std::filesystem::path& dir = scratch.path();
  ReplayServerConfig c = snapshotting_config(dir, 0.05);
  {
    Connected first(c);
    for (int q = 1; q <= 3; ++q) first.actor.send(transitions(q, numbered(10 * q, 10)));
    for (int q = 1; q <= 3; ++q) ASSERT_TRUE(first.actor.ack().accepted());
    const uint64_t before = first.server->stats().snapshots;
    ASSERT_TRUE(eventually(*first.server, [&](const ReplayServerStats& st) { return st.snapshots >= before + 2; }));
    // A child may be writing its .tmp now: the FIFO takes its place once it is renamed.
    bool held = false;
    for (int i = 0; i < 1000 && !held; ++i) held = ::mkfifo((c.snapshot_path + ".tmp").c_str(), 0600) == 0;
    ASSERT_TRUE(held);
    const uint64_t written = first.server->stats().snapshots;
    for (int q = 4; q <= 5; ++q) first.actor.send(transitions(q, numbered(10 * q, 10)));
    for (int q = 4; q <= 5; ++q) ASSERT_TRUE(first.actor.ack().accepted());
    ASSERT_TRUE(eventually(*first.server, [](const ReplayServerStats& st) { return st.size == 50; }));
    EXPECT_LE(first.server->stats().snapshots, written + 1) << "the FIFO holds every later snapshot";
    EXPECT_EQ(first.server->stats().journal_failures, 0u);
  }  // dies
  std::filesystem::remove(c.snapshot_path + ".tmp");
  ASSERT_EQ(read_snapshot(c.snapshot_path, c.shape).buffer.size(), 30);
  EXPECT_LE(journal_segments(c.snapshot_path + ".journal").size(), 4u) << "segments a snapshot holds are deleted";
  c.restore = true;
  c.snapshot_every_s = 0;
  std::ostringstream log_text;
  auto log =
      std::make_shared<spdlog::logger>("replay-test", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_text));
  RunningServer second(c, log);
  EXPECT_EQ(second->stats().size, 50);
  EXPECT_EQ(second->stats().inserted, 50);
  EXPECT_NE(log_text.str().find("read 20 transitions in 2 batches stored after the snapshot from the journal"),
            std::string::npos)
      << log_text.str();
  second.stop();
}

TEST(ReplayServer, RefusesARestoreWithoutASnapshotOrAJournal) {
  ReplayServerConfig c = config();
  c.snapshot_path = "/nonexistent/replay.snap";
  c.restore = true;
  try {
    ReplayServer server(c, quiet_logger());
    FAIL() << "restored from nothing";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/replay.snap"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace es
