// replay_bench: clients of a real es-replay over loopback, built from the library's own client code, so they
// speak proto/es.proto exactly as es-actor and es-learner do. bench/perf.py starts es-replay (with a rate
// limiter that never holds either side back) and runs one subcommand at a time against it:
//   ingest        N actor connections (one thread each, a ReplaySink apiece, es-actor's message size and
//                 window) sending one random batch over and over: transitions/s acknowledged, summed
//   sample        a learner (ReplaySource, es-learner's requests) drawing batches: transitions/s; then one
//                 request at a time on its own connection: p50/p99 request-to-decoded-batch latency
// One JSON line per measurement.

#include <spdlog/sinks/stdout_color_sinks.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "actor/replay_sink.h"
#include "bench/bench_util.h"
#include "learner/replay_source.h"
#include "learner/train_config.h"

namespace {

using es::bench::Clock;
using es::bench::seconds_since;

struct Common {
  std::string env = "Hopper-v2";
  std::string endpoint;  // the es-replay socket this subcommand talks to
  double seconds = 2.0;
};

std::shared_ptr<spdlog::logger> make_log() {
  auto log = std::make_shared<spdlog::logger>("replay_bench", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  log->set_level(spdlog::level::warn);
  return log;
}

es::wire::Identity identity(const Common& c, es::wire::Role role, const std::string& peer_id) {
  const es::env::EnvSpec spec = es::env::make_env(c.env)->spec();
  return {.role = role, .peer_id = peer_id, .env_id = c.env, .obs_dim = spec.obs_dim, .act_dim = spec.act_dim,
          .algo = "td3"};
}

es::TransitionBatch random_batch(const es::wire::Identity& me, int n, uint64_t seed) {
  es::Rng rng(seed);
  es::TransitionBatch b;
  b.resize(me.obs_dim, me.act_dim, n);
  for (es::Matrix* m : {&b.obs, &b.next_obs, &b.action, &b.reward})
    for (float& x : m->reshaped()) x = static_cast<float>(rng.uniform(-1, 1));
  b.terminated.setZero();
  b.truncated.setZero();
  return b;
}

// A learner connection of its own, for requests one at a time: blocks until the replay accepts the Hello.
class OneAtATime {
 public:
  OneAtATime(zmq::context_t& context, const Common& c, const std::string& peer_id,
             std::shared_ptr<spdlog::logger> log)
      : me_(identity(c, es::wire::ROLE_LEARNER, peer_id)), connection_(context, c.endpoint, me_, {}, std::move(log)) {
    while (!connection_.in_session()) connection_.receive(0.1, false, &reply_);
  }
  // The reply to one SampleRequest of n (nullptr when none came within 5 s).
  const es::wire::SampleReply* request(uint32_t n) {
    es::wire::SampleRequest& r = *request_.mutable_sample_request();
    r.set_request_id(next_id_++);
    r.set_batch_size(n);
    if (!connection_.send(request_)) return nullptr;
    const auto start = Clock::now();
    while (seconds_since(start) < 5.0) {
      if (connection_.receive(0.1, true, &reply_) == es::ReplayConnection::Event::kMessage &&
          reply_.has_sample_reply() && reply_.sample_reply().request_id() == r.request_id())
        return &reply_.sample_reply();
    }
    return nullptr;
  }
  const es::wire::Identity& me() const { return me_; }

 private:
  es::wire::Identity me_;
  es::ReplayConnection connection_;
  es::wire::Envelope request_, reply_;
  uint64_t next_id_ = 1;
};

void ingest(const Common& c, int actors, int per_message, int window) {
  zmq::context_t context(1);
  const auto log = make_log();
  const std::atomic<bool> stop{false};
  std::vector<double> rates(static_cast<size_t>(actors));
  std::vector<std::thread> threads;
  for (int i = 0; i < actors; ++i) {
    threads.emplace_back([&, i] {
      const es::wire::Identity me = identity(c, es::wire::ROLE_ACTOR, "bench-actor-" + std::to_string(i));
      es::ReplaySink sink(context, c.endpoint, me, {.window = window}, log, stop);
      const es::TransitionBatch batch = random_batch(me, per_message, static_cast<uint64_t>(i));
      sink.connect();
      for (const auto warm = Clock::now(); seconds_since(warm) < 0.2 * c.seconds;) sink.add(batch);
      const int64_t acked = sink.counters().transitions_acked;
      const auto start = Clock::now();
      while (seconds_since(start) < c.seconds) sink.add(batch);
      rates[static_cast<size_t>(i)] = static_cast<double>(sink.counters().transitions_acked - acked) /
                                      seconds_since(start);
      sink.drain(5.0);
    });
  }
  for (std::thread& t : threads) t.join();
  double total = 0;
  for (double r : rates) total += r;
  es::bench::JsonLine()
      .add("mode", "ingest")
      .add("actors", actors)
      .add("transitions_per_message", per_message)
      .add("transitions_per_s", total)
      .print();
}

double percentile(std::vector<double> v, double q) {
  const auto k = static_cast<size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

void sample(const Common& c, int batch_size, const es::ReplaySourceOptions& requests, int latency_requests) {
  zmq::context_t context(1);
  const auto log = make_log();
  es::ReplaySourceOptions options = requests;
  options.wait_s = 5.0;
  es::ReplaySource source(context, c.endpoint, identity(c, es::wire::ROLE_LEARNER, "bench-learner"), options, log);
  es::TransitionBatch batch;
  for (const auto warm = Clock::now(); seconds_since(warm) < 0.2 * c.seconds;) source.next(batch_size, &batch);
  int64_t batches = 0;
  const auto start = Clock::now();
  while (seconds_since(start) < c.seconds) batches += source.next(batch_size, &batch) ? 1 : 0;
  const double elapsed = seconds_since(start);
  const double rate = elapsed > 0 ? static_cast<double>(batches) * batch_size / elapsed : 0.0;

  // Latency: a learner's view of one round trip, from sending the request to holding the decoded batch.
  OneAtATime client(context, c, "bench-latency", log);
  std::vector<double> ms;
  ms.reserve(static_cast<size_t>(latency_requests));
  uint64_t size = 0;
  for (int i = 0; i < latency_requests; ++i) {
    const auto t = Clock::now();
    const es::wire::SampleReply* reply = client.request(static_cast<uint32_t>(batch_size));
    if (reply == nullptr) throw std::runtime_error("es-replay did not answer a sample request within 5 s");
    const std::string error = es::wire::decode(*reply, client.me().obs_dim, client.me().act_dim, &batch);
    if (!error.empty()) throw std::runtime_error("malformed sample: " + error);
    ms.push_back(1e3 * seconds_since(t));
    size = reply->stats().size();
  }
  es::bench::JsonLine()
      .add("mode", "sample")
      .add("batch_size", batch_size)
      .add("batches_per_request", requests.batches_per_request)
      .add("transitions_per_s", rate)
      .add("p50_ms", percentile(ms, 0.50))
      .add("p99_ms", percentile(ms, 0.99))
      .add("replay_size", static_cast<int64_t>(size))
      .print();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"replay_bench: loopback clients of a running es-replay"};
  app.require_subcommand(1);
  Common c;
  int actors = 1, per_message = 16, window = es::ReplaySinkOptions{}.window, batch_size = 256, latency_requests = 1000;
  es::ReplaySourceOptions requests;
  const auto common = [&](CLI::App* sub, const char* endpoint_help) {
    sub->add_option("--replay", c.endpoint, endpoint_help)->required();
    sub->add_option("--env", c.env, "Env id (dimensions)")->capture_default_str();
    sub->add_option("--seconds", c.seconds, "Timed seconds")->capture_default_str();
  };
  CLI::App* in = app.add_subcommand("ingest", "Actor connections inserting");
  common(in, "es-replay's actor endpoint");
  in->add_option("--actors", actors, "Connections, one thread each")->capture_default_str();
  in->add_option("--transitions-per-message", per_message, "Transitions per message")->capture_default_str();
  in->add_option("--window", window, "Unacknowledged messages per connection")->capture_default_str();
  CLI::App* out = app.add_subcommand("sample", "A learner sampling, then request latency");
  common(out, "es-replay's learner endpoint");
  out->add_option("--batch-size", batch_size, "Transitions per request")->capture_default_str();
  out->add_option("--prefetch", requests.prefetch, "Requests in flight while sampling")->capture_default_str();
  out->add_option("--batches-per-request", requests.batches_per_request, "Batches per request while sampling")
      ->capture_default_str();
  out->add_option("--latency-requests", latency_requests, "Requests timed one at a time")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (*in) ingest(c, actors, per_message, window);
    if (*out) sample(c, batch_size, requests, latency_requests);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "replay_bench: error: %s\n", e.what());
    return 1;
  }
}
