// The ZeroMQ seams in one process over loopback TCP: ReplaySink and ReplaySource against the real ReplayServer,
// WeightPublisher against WeightSubscriber. Everything a test waits for is bounded in time.

#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/ostream_sink.h>

#include <chrono>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "actor/replay_sink.h"
#include "actor/weight_subscriber.h"
#include "common/policy.h"
#include "learner/replay_source.h"
#include "learner/weight_publisher.h"
#include "replay/replay_server.h"
#include "tests/integration/tcp_proxy.h"

namespace es {
namespace {

using namespace std::chrono_literals;

constexpr int kObs = 11, kAct = 3;

std::shared_ptr<spdlog::logger> quiet_log() {
  return std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
}

wire::Identity identity(wire::Role role, const std::string& peer_id, const std::string& env = "Hopper-v2") {
  return {.role = role, .peer_id = peer_id, .env_id = env, .obs_dim = kObs, .act_dim = kAct, .algo = "td3"};
}

// A random port from 20000 up to the kernel's ephemeral range, so tests running side by side rarely meet and no
// outgoing connection's local end takes it first (one retrying a connect to it could: TCP self-connect).
int random_port() {
  static const int below_ephemeral = [] {
    int low = 32768;
    std::ifstream("/proc/sys/net/ipv4/ip_local_port_range") >> low;
    return low - 2;  // room for port + 1
  }();
  static std::mt19937 rng(std::random_device{}());
  return std::uniform_int_distribution<int>(20000, below_ephemeral - 1)(rng);
}

std::string endpoint(int port) { return "tcp://127.0.0.1:" + std::to_string(port); }

// A ReplayServer serving on its own thread. With min_size 1, samples_per_insert 1 and error buffer 16, it stores
// inserts until 16 + 1 transitions are in, then holds them until a learner samples.
class ServerThread {
 public:
  explicit ServerThread(int64_t min_size = 1, double error_buffer = 16, int actor_port = 0) {
    for (int attempt = 0; !server_; ++attempt) {
      ReplayServerConfig c;
      const int port = actor_port ? actor_port : random_port();
      c.actor_bind = endpoint(port);
      c.learner_bind = endpoint(port + 1);
      c.shape = {.env_id = "Hopper-v2", .obs_dim = kObs, .act_dim = kAct, .capacity = 10000,
                 .limiter = {.min_size_to_sample = min_size, .samples_per_insert = 1, .error_buffer = error_buffer}};
      c.algo = "td3";
      try {
        server_ = std::make_unique<ReplayServer>(c, quiet_log());
        actor_port_ = port;
      } catch (const std::runtime_error&) {  // the port is taken: try another
        if (actor_port || attempt > 20) throw;
      }
    }
    thread_ = std::thread([this] { server_->run(stop_); });
  }
  ~ServerThread() {
    stop_ = true;
    thread_.join();
  }
  ReplayServer& server() { return *server_; }
  std::string actors() const { return endpoint(actor_port_); }
  std::string learners() const { return endpoint(actor_port_ + 1); }
  int actor_port() const { return actor_port_; }

  // Waits up to 5 s for the published stats to satisfy done.
  template <typename Done>
  ReplayServerStats wait_for(Done done) {
    ReplayServerStats s = server_->stats();
    for (auto until = std::chrono::steady_clock::now() + 5s; !done(s) && std::chrono::steady_clock::now() < until;) {
      std::this_thread::sleep_for(10ms);
      s = server_->stats();
    }
    return s;
  }

 private:
  std::unique_ptr<ReplayServer> server_;
  int actor_port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TransitionBatch batch_of(int n) {
  TransitionBatch b;
  b.resize(kObs, kAct, n);
  b.obs.setConstant(0.5f);
  b.next_obs.setConstant(0.25f);
  b.action.setZero();
  b.reward.setOnes();
  b.terminated.setZero();
  b.truncated.setZero();
  b.truncated(n - 1) = 1.0f;  // each batch ends an episode of n steps
  return b;
}

// Samples batches of `batch` until the replay has reported `count` episodes (or 5 s pass); the episodes reported.
std::vector<wire::EpisodeStat> sample_episodes(ReplaySource& source, int batch, size_t count) {
  TransitionBatch out;
  std::vector<wire::EpisodeStat> episodes;
  for (auto until = std::chrono::steady_clock::now() + 5s;
       episodes.size() < count && std::chrono::steady_clock::now() < until;) {
    source.next(batch, &out);
    source.take_episodes(&episodes);
  }
  return episodes;
}

// An actor with a window of 2 batches of 8, full of batches the limiter holds: it lets inserts through up to 17
// transitions, so of the 5 batches sent 3 are stored and 2 held.
struct HeldActor {
  ServerThread replay;
  zmq::context_t context;
  std::atomic<bool> stop{false};
  ReplaySink sink{context, replay.actors(), identity(wire::ROLE_ACTOR, "actor-0"),
                  {.window = 2, .max_transitions_per_message = 8}, quiet_log(), stop};
  HeldActor() {
    sink.connect();
    for (int i = 0; i < 5; ++i) sink.add(batch_of(8));
    replay.wait_for([](const auto& s) { return s.held_inserts == 2; });
  }
};

TEST(ReplaySink, AFullWindowBlocksAddUntilStoppedAndEachStoredBatchIsAcked) {
  HeldActor a;
  const ReplayServerStats held = a.replay.server().stats();
  EXPECT_EQ(held.inserted, 24);
  EXPECT_EQ(held.held_inserts, 2u);
  std::thread stopper([&] {
    std::this_thread::sleep_for(300ms);
    a.stop = true;
  });
  a.sink.add(batch_of(8));  // the window is full: it blocks until stop
  stopper.join();
  const ReplaySinkCounters& c = a.sink.counters();
  EXPECT_EQ(c.sent, 5);
  EXPECT_EQ(c.acked, 3);
  EXPECT_EQ(c.transitions_acked, 24);
  EXPECT_EQ(c.dropped, 1);
  EXPECT_EQ(a.sink.in_flight(), 2);
  EXPECT_GE(c.ack_wait_s, 0.25);
}

TEST(ReplaySink, RefusedHelloThrowsNamingTheMismatch) {
  ServerThread replay;
  zmq::context_t context;
  std::atomic<bool> stop{false};
  ReplaySink sink(context, replay.actors(), identity(wire::ROLE_ACTOR, "actor-0", "Hopper-v3"), {}, quiet_log(), stop);
  try {
    sink.connect();
    FAIL() << "a Hopper-v3 actor was accepted by a Hopper-v2 replay";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("env differs"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Hopper-v3"), std::string::npos) << e.what();
  }
}

TEST(ReplaySink, ConnectGivesUpAfterItsTimeoutNamingTheEndpoint) {
  zmq::context_t context;
  std::atomic<bool> stop{false};
  const std::string nowhere = endpoint(random_port());  // no replay listens there
  ReplaySink sink(context, nowhere, identity(wire::ROLE_ACTOR, "actor-0"), {}, quiet_log(), stop);
  const auto start = std::chrono::steady_clock::now();
  try {
    sink.connect(/*timeout_s=*/0.5);
    FAIL() << "connect() returned without a replay";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(nowhere), std::string::npos) << e.what();
  }
  const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
  EXPECT_GE(took.count(), 0.5);
  EXPECT_LT(took.count(), 3.0);
}

TEST(ReplaySink, CarriesOnAcrossAReplayRestartCountingTheBatchesInFlightAsLost) {
  zmq::context_t context;
  std::atomic<bool> stop{false};
  auto replay = std::make_unique<ServerThread>();
  const int port = replay->actor_port();
  ReplaySink sink(context, replay->actors(), identity(wire::ROLE_ACTOR, "actor-0"),
                  {.window = 2,
                   .max_transitions_per_message = 8,
                   .connection = {.silence_s = 0.3, .hello_every_s = 0.1}},
                  quiet_log(), stop);
  sink.connect();
  for (int i = 0; i < 5; ++i) sink.add(batch_of(8));  // 3 stored, 2 held in flight
  replay->wait_for([](const auto& s) { return s.held_inserts == 2; });
  replay.reset();  // the replay goes away with the two batches it held
  replay = std::make_unique<ServerThread>(1, 16, port);
  sink.add(batch_of(8));  // blocks on the full window until the new replay accepts the actor
  EXPECT_EQ(sink.counters().lost, 2);
  const ReplayServerStats after = replay->wait_for([](const auto& s) { return s.inserted == 8; });
  EXPECT_EQ(after.inserted, 8) << "the batch sent after the restart is stored by the new replay";
  EXPECT_EQ(after.refusals.total, 0u) << "its sequence (6) continues the actor's, which a new replay takes as it comes";
}

TEST(ReplaySource, KeepsPrefetchRequestsInFlightAndServesBatches) {
  ServerThread replay(/*min_size=*/64, /*error_buffer=*/1000);
  zmq::context_t context;
  ReplaySource source(context, replay.learners(), identity(wire::ROLE_LEARNER, "learner"),
                      {.prefetch = 3, .wait_s = 0.05}, quiet_log());
  TransitionBatch out;
  auto until = std::chrono::steady_clock::now() + 5s;
  while (!source.next(16, &out) && replay.server().stats().queued_requests < 3 &&
         std::chrono::steady_clock::now() < until) {
  }
  EXPECT_EQ(replay.wait_for([](const auto& s) { return s.queued_requests == 3; }).queued_requests, 3u)
      << "before the replay has data, all prefetched requests wait there";
  std::atomic<bool> stop{false};
  ReplaySink sink(context, replay.actors(), identity(wire::ROLE_ACTOR, "actor-0"), {}, quiet_log(), stop);
  sink.connect();
  for (int i = 0; i < 8; ++i) sink.add(batch_of(10));
  sink.drain(0);  // sends the last batches packed
  bool got = false;
  for (until = std::chrono::steady_clock::now() + 5s; !got && std::chrono::steady_clock::now() < until;)
    got = source.next(16, &out);
  ASSERT_TRUE(got);
  EXPECT_EQ(out.size(), 16);
  EXPECT_EQ(out.reward(0), 1.0f);
  ASSERT_TRUE(source.has_stats());
  EXPECT_GE(source.stats().inserted(), 64u) << "sampling starts at the replay's min size";
  const std::vector<wire::EpisodeStat> episodes = sample_episodes(source, 16, 8);
  ASSERT_EQ(episodes.size(), 8u) << "each batch ended one episode, each reported once";
  EXPECT_EQ(episodes[0].length(), 10u);
  EXPECT_DOUBLE_EQ(episodes[0].episode_return(), 10.0);
  EXPECT_FALSE(episodes[0].terminated());
}

TEST(ReplaySource, FinishingTheRunLetsAHeldActorDrainAtOnceAndTellsItToStop) {
  HeldActor a;  // nothing samples
  EXPECT_FALSE(a.sink.run_finished());
  ReplaySource source(a.context, a.replay.learners(), identity(wire::ROLE_LEARNER, "learner"), {}, quiet_log());
  wire::RunFinished done;
  done.set_learner_updates(12);
  EXPECT_TRUE(source.finish(done, 3.0)) << "the replay answers it";
  EXPECT_TRUE(a.replay.wait_for([](const auto& s) { return s.run_finished; }).run_finished);
  const auto start = std::chrono::steady_clock::now();
  a.sink.drain(3.0);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0)
      << "the drain waits on no limiter";
  EXPECT_EQ(a.sink.counters().acked, 5);
  EXPECT_EQ(a.sink.counters().unconfirmed, 0);
  EXPECT_TRUE(a.sink.run_finished()) << "the acks said so";
  EXPECT_EQ(a.replay.wait_for([](const auto& s) { return s.inserted == 40; }).inserted, 40);

  ReplaySink late(a.context, a.replay.actors(), identity(wire::ROLE_ACTOR, "actor-1"), {}, quiet_log(), a.stop);
  late.connect();
  EXPECT_TRUE(late.run_finished()) << "the HelloReply says so to an actor that comes after the end";
}

TEST(ReplaySource, FinishGivesUpAfterItsTimeoutWithoutAReplay) {
  zmq::context_t context;
  ReplaySource source(context, endpoint(random_port()), identity(wire::ROLE_LEARNER, "learner"), {}, quiet_log());
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(source.finish(wire::RunFinished{}, 0.5));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(took, 0.5);
  EXPECT_LT(took, 2.0);
}

// A connection cut while the replay held what a client awaited: the replies sent meanwhile are lost, and the
// client learns which at its next Hello (the replay's heartbeat closes the connection of a peer paused for 10 s).
constexpr ReplayConnectionOptions kQuickToNoticeSilence{.silence_s = 0.3, .hello_every_s = 0.1};

TEST(ReplaySink, AfterACutConnectionTakesTheBatchesWhoseAcksWereLostAsAnswered) {
  ServerThread replay;
  test::TcpProxy proxy(replay.actor_port());
  zmq::context_t context;
  std::atomic<bool> stop{false};
  ReplaySink sink(context, proxy.endpoint(), identity(wire::ROLE_ACTOR, "actor-0"),
                  {.window = 2, .max_transitions_per_message = 8, .connection = kQuickToNoticeSilence}, quiet_log(),
                  stop);
  sink.connect();
  for (int i = 0; i < 5; ++i) sink.add(batch_of(8));  // 3 stored, 2 held
  replay.wait_for([](const auto& s) { return s.held_inserts == 2; });
  proxy.cut(/*refuse=*/true);
  ReplaySource learner(context, replay.learners(), identity(wire::ROLE_LEARNER, "learner"), {.prefetch = 2},
                       quiet_log());
  TransitionBatch out;
  for (auto until = std::chrono::steady_clock::now() + 5s;
       replay.server().stats().inserted < 40 && std::chrono::steady_clock::now() < until;)
    learner.next(8, &out);  // each sample lets a held batch land; its ack has no connection to go to
  ASSERT_EQ(replay.server().stats().inserted, 40);
  proxy.reopen();
  sink.drain(5.0);
  EXPECT_EQ(sink.counters().acked, 5) << "the two whose acks were lost count as answered";
  EXPECT_EQ(sink.counters().unconfirmed, 0) << "the drain did not wait in vain";
  EXPECT_EQ(sink.counters().lost, 0);
  EXPECT_EQ(sink.counters().transitions_acked, 40);
}

TEST(ReplaySource, AfterACutConnectionAsksAgainForTheBatchesWhoseRepliesWereLost) {
  ServerThread replay(/*min_size=*/64, /*error_buffer=*/1000);
  test::TcpProxy proxy(replay.actor_port() + 1);
  zmq::context_t context;
  ReplaySource source(context, proxy.endpoint(), identity(wire::ROLE_LEARNER, "learner"),
                      {.prefetch = 3, .batches_per_request = 1, .wait_s = 0.05, .connection = kQuickToNoticeSilence},
                      quiet_log());
  TransitionBatch out;
  for (auto until = std::chrono::steady_clock::now() + 5s;
       replay.server().stats().queued_requests < 3 && std::chrono::steady_clock::now() < until;)
    source.next(16, &out);
  ASSERT_EQ(replay.server().stats().queued_requests, 3u);
  proxy.cut(/*refuse=*/true);
  std::atomic<bool> stop{false};
  ReplaySink sink(context, replay.actors(), identity(wire::ROLE_ACTOR, "actor-0"), {}, quiet_log(), stop);
  sink.connect();
  for (int i = 0; i < 8; ++i) sink.add(batch_of(10));
  sink.drain(3.0);  // the min size: the three requests are served, their replies lost
  EXPECT_EQ(replay.wait_for([](const auto& s) { return s.sampled == 48; }).sampled, 48u);
  proxy.reopen();
  bool got = false;
  for (auto until = std::chrono::steady_clock::now() + 5s; !got && std::chrono::steady_clock::now() < until;)
    got = source.next(16, &out);
  EXPECT_TRUE(got) << "the learner asked again instead of waiting for replies that will never come";
  EXPECT_EQ(out.size(), 16);
}

// A request asks for several batches, handed out one per next(), but never for more than the replay samples at
// once: here 2 of 8 (its largest sample is 2 x an error buffer of 16), where 10 were asked for.
TEST(ReplaySource, TakesSeveralBatchesPerRequestUpToTheReplaysLargestSample) {
  HeldActor a;  // 24 stored, 16 held: a sample of 32 is allowed, and then no other until more is inserted
  std::ostringstream log_text;
  auto log = std::make_shared<spdlog::logger>("learner", std::make_shared<spdlog::sinks::ostream_sink_st>(log_text));
  ReplaySource source(a.context, a.replay.learners(), identity(wire::ROLE_LEARNER, "learner"),
                      {.prefetch = 1, .batches_per_request = 10, .wait_s = 0.05}, log);
  TransitionBatch out;
  bool got = false;
  for (auto until = std::chrono::steady_clock::now() + 5s; !got && std::chrono::steady_clock::now() < until;)
    got = source.next(8, &out);
  ASSERT_TRUE(got);
  EXPECT_EQ(a.replay.wait_for([](const auto& s) { return s.sampled == 32; }).sampled, 32u)
      << "one request, for the 4 batches of 8 that the largest sample holds";
  EXPECT_NE(log_text.str().find("samples at most 32 transitions at once: 4 batches of 8 per request, not 10"),
            std::string::npos)
      << log_text.str();
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(source.next(8, &out)) << "the rest of the reply, with no wait";
    EXPECT_EQ(out.size(), 8);
  }
  EXPECT_FALSE(source.next(8, &out)) << "the next request is held: nothing was inserted since";
  EXPECT_EQ(a.replay.server().stats().sampled, 32u);
}

TEST(ReplaySource, SaysWhenItIsAboutToWaitForABatchAndOnlyThen) {
  HeldActor a;  // 24 stored, 16 held: a sample of 32 is allowed, and then no other until more is inserted
  int waits = 0;
  ReplaySource source(a.context, a.replay.learners(), identity(wire::ROLE_LEARNER, "learner"),
                      {.prefetch = 1, .batches_per_request = 4, .wait_s = 0.05, .before_wait = [&] { ++waits; }},
                      quiet_log());
  TransitionBatch out;
  bool got = false;
  for (auto until = std::chrono::steady_clock::now() + 5s; !got && std::chrono::steady_clock::now() < until;)
    got = source.next(8, &out);
  ASSERT_TRUE(got);
  waits = 0;  // the handshake and the first reply may or may not have been waited for, as the threads ran
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(source.next(8, &out));
  EXPECT_EQ(waits, 0) << "the rest of the reply was at hand";
  EXPECT_FALSE(source.next(8, &out)) << "the next request is held: nothing was inserted since";
  EXPECT_GT(waits, 0) << "and so it waited";
}

TEST(ReplaySource, WarnsOfAReplayWhoseSamplesPerInsertAreNotWhatItsFlagsAskFor) {
  ServerThread replay;  // 1 sample per insert
  zmq::context_t context;
  for (const double asked : {1.0, 16.0}) {
    std::ostringstream out;
    auto log = std::make_shared<spdlog::logger>("learner", std::make_shared<spdlog::sinks::ostream_sink_st>(out));
    // Each its own peer_id: the first one's connection may not be seen gone when the second says Hello.
    ReplaySource source(context, replay.learners(), identity(wire::ROLE_LEARNER, "learner-" + std::to_string(asked)),
                        {.wait_s = 0.2, .samples_per_insert = asked}, log);
    TransitionBatch batch;
    source.next(16, &batch);  // the handshake; nothing is stored, so no batch
    const bool warned = out.str().find("samples 1 transitions per transition inserted, where this learner's "
                                       "--batch-size x --utd asks for 16: it makes 0.0625 updates per env step") !=
                        std::string::npos;
    EXPECT_EQ(warned, asked == 16.0) << out.str();
  }
}

TEST(ReplaySink, PacksBatchesWhileTheReplayTakesThemAsTheyComeAndStartsAMessageForEachPolicyVersion) {
  ServerThread replay(/*min_size=*/8, /*error_buffer=*/1000);
  zmq::context_t context;
  std::atomic<bool> stop{false};
  ReplaySink sink(context, replay.actors(), identity(wire::ROLE_ACTOR, "actor-0"),
                  {.max_transitions_per_message = 32}, quiet_log(), stop);
  sink.connect();
  for (int i = 0; i < 3; ++i) sink.add(batch_of(8));
  EXPECT_EQ(sink.counters().sent, 0);
  EXPECT_EQ(sink.packed(), 24);
  sink.add(batch_of(8));  // 32: no room for another batch
  EXPECT_EQ(sink.counters().sent, 1);
  sink.add(batch_of(8));
  EXPECT_EQ(replay.wait_for([](const auto& s) { return s.inserted == 32; }).inserted, 32);
  sink.set_policy_version(7);
  sink.add(batch_of(8));  // the version-0 batch goes first, in a message of its own
  EXPECT_EQ(sink.counters().sent, 2);
  EXPECT_EQ(sink.packed(), 8);
  sink.drain(3.0);
  EXPECT_EQ(sink.counters().sent, 3);
  EXPECT_EQ(sink.counters().acked, 3);
  EXPECT_EQ(sink.counters().transitions_acked, 48);
  const ReplayServerStats s = replay.wait_for([](const auto& s) { return s.inserted == 48; });
  EXPECT_EQ(s.inserted, 48);
  EXPECT_EQ(s.refusals.total, 0u);

  ReplaySource source(context, replay.learners(), identity(wire::ROLE_LEARNER, "learner"), {.wait_s = 0.05},
                      quiet_log());
  const std::vector<wire::EpisodeStat> episodes = sample_episodes(source, 4, 6);
  ASSERT_EQ(episodes.size(), 6u) << "each batch ended an episode, packed or not";
  for (const wire::EpisodeStat& e : episodes) EXPECT_EQ(e.length(), 8u);
  ASSERT_TRUE(source.has_stats());
  ASSERT_EQ(source.stats().actors_size(), 1);
  EXPECT_EQ(source.stats().actors(0).policy_version(), 7u);
  EXPECT_EQ(source.stats().actors(0).env_steps(), 48u);
}

TEST(ReplaySink, APackedMessageHoldsAtMostAWindowOfBatches) {
  ServerThread replay(/*min_size=*/8, /*error_buffer=*/1000);
  zmq::context_t context;
  std::atomic<bool> stop{false};
  ReplaySink sink(context, replay.actors(), identity(wire::ROLE_ACTOR, "actor-0"),
                  {.window = 2, .max_transitions_per_message = 64}, quiet_log(), stop);
  sink.connect();
  sink.add(batch_of(8));
  EXPECT_EQ(sink.counters().sent, 0);
  sink.add(batch_of(8));
  EXPECT_EQ(sink.counters().sent, 1) << "two batches fill a window of two";
  EXPECT_EQ(sink.in_flight(), 2);
  sink.add(batch_of(8));
  EXPECT_EQ(sink.packed(), 8);
  sink.drain(3.0);
  EXPECT_EQ(sink.counters().acked, 2);
  EXPECT_EQ(sink.counters().transitions_acked, 24);
  EXPECT_EQ(sink.in_flight(), 0);
}

TEST(ReplaySink, SumsTheEpisodesOfAnActorsEnvsApart) {
  ServerThread replay(/*min_size=*/8, /*error_buffer=*/1000);
  zmq::context_t context;
  std::atomic<bool> stop{false};
  ReplaySink sink(context, replay.actors(), identity(wire::ROLE_ACTOR, "actor-0"),
                  {.max_transitions_per_message = 6, .envs = 2}, quiet_log(), stop);
  sink.connect();
  // Round-robin from two envs: env 0 earns 1 a step and ends its episode (terminated) at its 3rd step, env 1
  // earns 10 a step and is cut by the time limit at its 5th; the batches split both episodes.
  TransitionBatch b = batch_of(6);
  b.truncated.setZero();
  for (int i = 0; i < 6; ++i) b.reward(i) = i % 2 == 0 ? 1.0f : 10.0f;
  TransitionBatch first = b, second = b;
  first.terminated(4) = 1.0f;   // env 0's 3rd step
  second.truncated(3) = 1.0f;   // env 1's 5th step (stream position 9)
  sink.add(first);
  sink.add(second);
  ReplaySource source(context, replay.learners(), identity(wire::ROLE_LEARNER, "learner"), {.wait_s = 0.05},
                      quiet_log());
  const std::vector<wire::EpisodeStat> episodes = sample_episodes(source, 4, 2);
  ASSERT_EQ(episodes.size(), 2u);
  EXPECT_EQ(episodes[0].length(), 3u);
  EXPECT_DOUBLE_EQ(episodes[0].episode_return(), 3.0);
  EXPECT_TRUE(episodes[0].terminated());
  EXPECT_EQ(episodes[1].length(), 5u);
  EXPECT_DOUBLE_EQ(episodes[1].episode_return(), 50.0);
  EXPECT_FALSE(episodes[1].terminated());
}

// A weight publisher for a learner on env, bound to a free port of the tests' range.
std::unique_ptr<WeightPublisher> bind_publisher(zmq::context_t& context, const std::string& env,
                                                const std::vector<int>& widths) {
  for (int attempt = 0;; ++attempt) {
    try {
      return std::make_unique<WeightPublisher>(context, endpoint(random_port()),
                                               identity(wire::ROLE_LEARNER, "learner", env), widths, quiet_log());
    } catch (const std::runtime_error&) {  // the port is taken: try another
      if (attempt > 20) throw;
    }
  }
}

TEST(Weights, ALateSubscriberGetsTheCurrentWeightsAtOnce) {
  zmq::context_t context;
  const std::vector<int> widths{kObs, 4, kAct};
  const auto count = static_cast<size_t>(nn::parameter_count(policy_spec_from_widths(widths, kAct)));
  const std::vector<float> params(count, 0.5f);
  const auto publisher = bind_publisher(context, "Hopper-v2", widths);
  publisher->publish(7, 6, params);  // before anyone listens
  WeightSubscriber subscriber(context, publisher->endpoint(), identity(wire::ROLE_ACTOR, "actor-0"), quiet_log());
  bool got = false;
  for (auto until = std::chrono::steady_clock::now() + 5s; !got && std::chrono::steady_clock::now() < until;) {
    publisher->poll();
    got = subscriber.wait_first(0.02);
  }
  ASSERT_TRUE(got) << "the subscription should have made the publisher re-send version 7";
  std::vector<float> received;
  EXPECT_EQ(subscriber.latest(0, &received), 7u);
  EXPECT_EQ(received, params);
  EXPECT_EQ(subscriber.layer_widths(), widths);
  EXPECT_EQ(subscriber.learner_updates(), 6u);
  EXPECT_FALSE(subscriber.latest(7, &received)) << "nothing newer than what the actor holds";
}

// Polls publisher and subscriber until latest(have) hands over weights, for up to 5 s.
std::optional<uint64_t> await_weights(WeightPublisher& publisher, WeightSubscriber& subscriber, uint64_t have,
                                      std::vector<float>* params) {
  for (auto until = std::chrono::steady_clock::now() + 5s; std::chrono::steady_clock::now() < until;) {
    publisher.poll();
    if (const auto version = subscriber.latest(have, params)) return version;
    std::this_thread::sleep_for(10ms);
  }
  return std::nullopt;
}

TEST(Weights, ARestartedLearnersWeightsAreTakenThoughTheirVersionsStartLower) {
  zmq::context_t context;
  const std::vector<int> widths{kObs, 4, kAct};
  const auto count = static_cast<size_t>(nn::parameter_count(policy_spec_from_widths(widths, kAct)));
  auto first = bind_publisher(context, "Hopper-v2", widths);
  const std::string at = first->endpoint();
  first->publish(501, 500, std::vector<float>(count, 0.5f));
  WeightSubscriber subscriber(context, at, identity(wire::ROLE_ACTOR, "actor-0"), quiet_log());
  std::vector<float> received;
  ASSERT_EQ(await_weights(*first, subscriber, 0, &received), 501u);

  // The learner dies and is started again from its checkpoint at update 300, on the same endpoint (free once
  // ZeroMQ's I/O thread has closed the first's listener).
  first.reset();
  std::unique_ptr<WeightPublisher> restarted;
  for (auto until = std::chrono::steady_clock::now() + 5s; !restarted;) {
    try {
      restarted = std::make_unique<WeightPublisher>(context, at, identity(wire::ROLE_LEARNER, "learner", "Hopper-v2"),
                                                    widths, quiet_log());
    } catch (const std::runtime_error&) {
      if (std::chrono::steady_clock::now() > until) throw;
      std::this_thread::sleep_for(10ms);
    }
  }
  WeightPublisher& second = *restarted;
  second.publish(301, 300, std::vector<float>(count, -0.25f));
  EXPECT_EQ(await_weights(second, subscriber, 501, &received), 301u) << "the restarted learner's weights act";
  EXPECT_EQ(received, std::vector<float>(count, -0.25f));
  EXPECT_EQ(subscriber.learner_updates(), 300u);
  EXPECT_EQ(subscriber.refused(), 0);
  EXPECT_FALSE(subscriber.latest(301, &received)) << "nothing newer than what the actor holds";
  second.publish(401, 400, std::vector<float>(count, 1.0f));
  EXPECT_EQ(await_weights(second, subscriber, 301, &received), 401u);
}

// Publishes version 1 of these weights until a subscriber of the Hopper-v2 actor has either taken or refused them.
int64_t refusals_of(const std::string& env, const std::vector<int>& widths, size_t param_count) {
  zmq::context_t context;
  const auto publisher = bind_publisher(context, env, widths);
  publisher->publish(1, 0, std::vector<float>(param_count, 0.0f));
  WeightSubscriber subscriber(context, publisher->endpoint(), identity(wire::ROLE_ACTOR, "actor-0"), quiet_log());
  for (auto until = std::chrono::steady_clock::now() + 5s;
       subscriber.refused() == 0 && !subscriber.wait_first(0.02) && std::chrono::steady_clock::now() < until;)
    publisher->poll();
  return subscriber.refused();
}

TEST(Weights, MismatchedWeightsAreRefusedAndCounted) {
  const std::vector<int> widths{kObs, 4, kAct};
  const auto count = static_cast<size_t>(nn::parameter_count(policy_spec_from_widths(widths, kAct)));
  EXPECT_EQ(refusals_of("Hopper-v2", widths, count), 0) << "matching weights are taken";
  EXPECT_GE(refusals_of("Hopper-v3", widths, count), 1) << "another env";
  EXPECT_GE(refusals_of("Hopper-v2", widths, count - 1), 1) << "a parameter count the widths do not give";
  EXPECT_GE(refusals_of("Hopper-v2", {kObs + 1, 4, kAct}, count), 1) << "another input width";
}

}  // namespace
}  // namespace es
