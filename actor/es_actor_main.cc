// es-actor: one actor of a distributed run. It steps its own env (or --envs of them in turn) with the newest weights
// es-learner published and sends its transitions to es-replay, until SIGTERM, --max-steps or the replay's word
// that the learner finished the run, then hands over the last of them for up to --drain-timeout. It takes the same
// training flags as every process of the run (es-launch passes them all alike) and uses those that concern acting:
// env, model, seed and exploration noise. Its policy's shape comes with the weights, so it needs no --hidden.
//
// Random actions: the actor acts uniformly at random until the learner publishes weights it has trained, which
// it begins once the fleet has taken --start-steps env steps, so the fleet's random warm-up is --start-steps in
// all however many actors share it, and an actor that joins later acts with the current weights at once.

#include <spdlog/sinks/stdout_color_sinks.h>

#include <chrono>

#include "actor/actor_loop.h"
#include "actor/patient_wait.h"
#include "actor/replay_sink.h"
#include "actor/weight_subscriber.h"
#include "common/error_line.h"
#include "learner/command_line.h"

namespace {

// Actor i's random streams are stream kActorStreams + i of the run seed, apart from es-train's and the learner's;
// started again for the r-th time, stream kActorStreams + i + 2^32 r, so that it does not repeat its predecessor's
// resets and noise.
constexpr uint64_t kActorStreams = 1000;
uint64_t actor_stream(int actor_id, int restart_count) {
  return kActorStreams + static_cast<uint64_t>(actor_id) + (static_cast<uint64_t>(restart_count) << 32);
}

struct ActorFlags {
  std::string replay = "tcp://127.0.0.1:5555";
  std::string learner = "tcp://127.0.0.1:5557";
  int actor_id = 0;
  int restart_count = 0;
  int window = es::ReplaySinkOptions{}.window;
  // Small batches keep the weight lag short: while the replay's limiter holds actors back, each actor has a batch
  // waiting there, in a message of its own (on Hopper with 2 actors, 16 per message and weights published every 10
  // updates, ~90 updates of lag were measured; a fixed window of 4 gave ~185). While the replay takes batches as
  // they come, the sink packs them into fewer messages, each of which costs a thread wake-up (ReplaySink).
  int transitions_per_message = 16;
  int max_transitions_per_message = es::ReplaySinkOptions{}.max_transitions_per_message;
  // Envs stepped in turn, with one batched policy forward pass per round: the weights are read from memory once
  // per round instead of once per env step.
  int envs = 1;
  int64_t max_steps = 0;
  // Short, since an actor stopped while its learner is away would wait it out: the limiter holds its last batches.
  double drain_timeout_s = 2;
  double replay_timeout_s = 5;
  // 0: wait for es-replay and es-learner for as long as it takes (an actor may start before them).
  double connect_timeout_s = 0;
  double status_every_s = 10;
};

void add_actor_flags(CLI::App& app, ActorFlags& f) {
  // Endpoints and ids differ per process, so they stay out of config files.
  app.add_option("--replay", f.replay, "es-replay's actor endpoint")->capture_default_str()->configurable(false);
  app.add_option("--learner", f.learner, "es-learner's weights endpoint")->capture_default_str()->configurable(false);
  app.add_option("--actor-id", f.actor_id, "This actor's number: its peer id is actor-<id>, its seed stream 1000+id")
      ->capture_default_str()->configurable(false)->check(es::non_negative());
  app.add_option("--restart-count", f.restart_count,
                 "Times this actor id was started before in this run (es-launch counts them): each start draws random "
                 "streams of its own")
      ->capture_default_str()->configurable(false)->check(es::non_negative());
  app.add_option("--window", f.window,
                 "Unacknowledged batches in flight before the actor blocks (one while the replay's limiter holds them)")
      ->capture_default_str()->check(CLI::Range(1, 64));
  app.add_option("--transitions-per-message", f.transitions_per_message,
                 "Transitions per batch: each batch acts with one policy version, and goes in a message of its own "
                 "while the replay's limiter holds this actor")
      ->capture_default_str()->check(CLI::Range(1, 4096));
  app.add_option("--max-transitions-per-message", f.max_transitions_per_message,
                 "While the window is whole, batches are packed into messages of up to this many transitions (and "
                 "--window batches)")
      ->capture_default_str()->check(CLI::Range(1, 4096));
  app.add_option("--envs", f.envs, "Envs this actor steps in turn, acting for all of them in one forward pass "
                 "(--transitions-per-message must be a multiple)")
      ->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--max-steps", f.max_steps, "Stop after this many env steps (0: run until SIGTERM)")
      ->capture_default_str()->check(es::non_negative());
  app.add_option("--drain-timeout", f.drain_timeout_s,
                 "Seconds to go on sending the last transitions, and waiting for their acks, on SIGTERM, after "
                 "--max-steps or at the end of the run")
      ->capture_default_str()->check(es::non_negative());
  app.add_option("--replay-timeout", f.replay_timeout_s, "Seconds without an ack before the replay is presumed gone")
      ->capture_default_str()->check(es::positive());
  app.add_option("--connect-timeout", f.connect_timeout_s,
                 "Seconds to wait for es-replay and then es-learner before giving up with an error (0: no limit)")
      ->capture_default_str()->check(es::non_negative());
  app.add_option("--status-every", f.status_every_s, "Seconds between status lines on stderr")
      ->capture_default_str()->check(es::positive());
}

}  // namespace

int main(int argc, char** argv) {
  es::TrainConfig config;
  ActorFlags flags;
  CLI::App app{"es-actor: one actor of a distributed es-rl run (see es-launch)"};
  es::add_train_flags(app, config);
  add_actor_flags(app, flags);
  if (const auto exit_code = es::parse_command_line(app, config, argc, argv, "es-actor")) return *exit_code;
  if (flags.transitions_per_message % flags.envs != 0) {  // refused before connecting, not once weights arrive
    es::print_error("es-actor", "--transitions-per-message " + std::to_string(flags.transitions_per_message) +
                                    " is not a multiple of --envs " + std::to_string(flags.envs));
    return 2;
  }
  const std::string peer_id = "actor-" + std::to_string(flags.actor_id);
  auto log = std::make_shared<spdlog::logger>(peer_id, std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  log->flush_on(spdlog::level::info);
  try {
    const std::atomic<bool>& stop = es::stop_on_signals();
    zmq::context_t context(1);
    std::vector<std::unique_ptr<es::env::Env>> envs;
    for (int i = 0; i < flags.envs; ++i) envs.push_back(es::env::make_env(config.env, es::env_options(config)));
    const es::env::EnvSpec spec = envs.front()->spec();
    const es::wire::Identity me{.role = es::wire::ROLE_ACTOR,
                                .peer_id = peer_id,
                                .env_id = config.env,
                                .obs_dim = spec.obs_dim,
                                .act_dim = spec.act_dim,
                                .algo = config.algo,
                                .env_digest = spec.digest};
    es::ReplaySink sink(
        context, flags.replay, me,
        {.window = flags.window,
         .max_transitions_per_message = flags.max_transitions_per_message,
         .envs = flags.envs,
         .stop_grace_s = flags.drain_timeout_s,
         .connection = {.silence_s = flags.replay_timeout_s}},
        log, stop);
    es::WeightSubscriber weights(context, flags.learner, me, log);
    const uint64_t stream = actor_stream(flags.actor_id, flags.restart_count);
    log->info("{} on {}: transitions to es-replay at {}, weights from es-learner at {}; random stream {} of seed {}",
              peer_id, config.env, flags.replay, flags.learner, stream, config.seed);
    sink.connect(flags.connect_timeout_s);
    es::wait_patiently([&] { return sink.run_finished() || weights.wait_first(0.1); },
                       "weights from es-learner at " + flags.learner, flags.connect_timeout_s, stop, *log);
    if (sink.run_finished()) log->info("the run is finished (es-replay says so): nothing to do");
    if (stop.load() || sink.run_finished()) return 0;

    es::ExplorationConfig exploration = config.exploration;
    exploration.start_steps = 0;  // random until trained weights arrive (see the top of this file)
    es::ActorLoop actor(std::move(envs),
                        es::Policy(es::policy_spec_from_widths(weights.layer_widths(), spec.act_dim),
                                   es::ActionBox(spec.action_low, spec.action_high)),
                        exploration, es::Rng::derive(config.seed, stream).next_u64(), flags.transitions_per_message);
    int64_t episodes = 0;
    double last_return = 0;
    const auto status = [&] {
      const es::ReplaySinkCounters& c = sink.counters();
      log->info("{} env steps, {} episodes (last return {:.1f}), policy version {}, {} batches acked ({} "
                "transitions), {} lost, {} refused, {} dropped, {} unconfirmed, ack wait {:.1f} s, {} weights refused",
                actor.steps(), episodes, last_return, actor.policy_version(), c.acked, c.transitions_acked, c.lost,
                c.refused, c.dropped, c.unconfirmed, c.ack_wait_s, weights.refused());
    };
    const auto status_every = std::chrono::duration<double>(flags.status_every_s);
    auto next_status = std::chrono::steady_clock::now() + status_every;
    const auto go_on = [&] {
      return !stop.load(std::memory_order_relaxed) && !sink.run_finished() &&
             (flags.max_steps == 0 || actor.steps() < flags.max_steps);
    };
    while (go_on()) {
      // New weights are taken between batches only: every batch then acts with the one version it reports, and
      // the SUB socket is checked once per batch rather than once per env step (each check is a few syscalls).
      if (actor.between_batches()) {
        // Under backpressure, wait before acting rather than after: the batch then acts with the newest weights.
        sink.wait_for_room();
        if (!go_on()) break;
        weights.poll();
        if (weights.learner_updates() > 0 && actor.sync(weights)) sink.set_policy_version(actor.policy_version());
      }
      for (const es::EpisodeEnd& end : actor.step(sink)) {
        ++episodes;
        last_return = end.episode_return;
      }
      if (const auto now = std::chrono::steady_clock::now(); now >= next_status) {
        status();
        // One line however long the actor was blocked (or paused): the ones it missed are not made up for.
        while (next_status <= now)
          next_status += std::chrono::duration_cast<std::chrono::steady_clock::duration>(status_every);
      }
    }
    // Hand over the rest and wait for its acks, for --drain-timeout at most: after --max-steps, at the end of the
    // run, and on SIGTERM too (the sink goes on waiting for that long after a stop).
    actor.flush(sink);
    sink.drain(flags.drain_timeout_s);
    status();
    if (sink.run_finished()) log->info("stopped: the run is finished");
    return 0;
  } catch (const std::exception& e) {
    es::print_error("es-actor", e.what());
    return 1;
  }
}
