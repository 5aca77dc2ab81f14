// actor_bench: env steps/s of the real ActorLoop (policy inference, exploration noise, batching; a sink that
// drops the batches) next to raw MuJoCo stepping the same model, for each --env. Raw is MuJoCo 2.2.2 alone:
// mj_loadXML on our model file, the env's frame skip, qpos and qvel copied into an observation buffer. Two modes:
//   raw                     uniform random controls in the ctrlrange, restarting with plain MuJoCo's reset
//                           (mj_resetData, mj_forward) as often as the actor's episodes ended while it warmed up (a
//                           fallen Humanoid lying in contact costs more per step than a standing one, so a rollout
//                           that never resets would measure another state distribution);
//   raw_actor_trajectories  exactly the steps the actor took in this round's timed windows, again: each piece of
//                           them (from a window's start, or an episode's reset, to its end) from its recorded
//                           integration state with its recorded controls, each checked to end in the actor's env's
//                           state bit for bit; a piece restarts with the envs' reset_physics. The work an actor
//                           cannot avoid: the controls matter (an untrained policy's nearly constant actions make
//                           other contacts than uniform random ones).
// Rounds interleave the modes; one JSON line per env, mode and round. The actor's lines also carry its ratios within
// the round: over_raw (over this round's raw) and over_same (over the replay of that very window, timed right
// after it), so a drift of the machine's speed between rounds cancels in them. With --envs N the actor steps N envs
// in turn, acting for all of them in one batched forward pass (es-actor's --envs); its rates count env steps.
// With --replay (one env), actor_sent steps the same ActorLoop into es-actor's ReplaySink, with es-actor's defaults
// for packing batches into messages, sending them over ZeroMQ to the es-replay there and reading its acks:
// es-actor's loop less its weight polling (it waits for room in the window before each batch, as es-actor does).
// Its steps are replayed too.
// With --policy (one env), every mode runs twice in each round: acting with a freshly initialized policy, and with a
// trained one (a run's policy.bin). The two make different physics: an untrained TD3 policy's nearly constant
// actions hold a HalfCheetah on the ground in two contacts and fell a Hopper within 30 steps, where a trained one
// runs; each JSON line names its "policy", "fresh" or "trained". The raw modes' lines also give the physics' load
// per mj_step (contacts, constraint rows, solver iterations), which their speeds follow.

#include <mujoco/mujoco.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <iterator>
#include <map>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "actor/actor_loop.h"
#include "actor/replay_sink.h"
#include "bench/bench_util.h"
#include "common/env/mujoco_env.h"
#include "common/env/physics_reset.h"
#include "common/policy_file.h"
#include "learner/agent_factory.h"
#include "learner/train_config.h"

namespace {

// The MJCF file of each benchmarked task (common/env/models/).
const std::map<std::string, std::string> kModelFiles = {{"Hopper-v2", "hopper.xml"},
                                                        {"HalfCheetah-v2", "half_cheetah.xml"},
                                                        {"Ant-v2", "ant.xml"},
                                                        {"Humanoid-v2", "humanoid.xml"}};
// MuJoCo's integration state: what the next mj_step reads, so restoring it continues a simulation bit for bit.
std::vector<double> physics_state(const mjModel* m, const mjData* d) {
  std::vector<double> state{d->time};
  state.insert(state.end(), d->qpos, d->qpos + m->nq);
  state.insert(state.end(), d->qvel, d->qvel + m->nv);
  state.insert(state.end(), d->act, d->act + m->na);
  state.insert(state.end(), d->qacc_warmstart, d->qacc_warmstart + m->nv);
  return state;
}

// Writes back what physics_state read, in its order. No mj_forward after: it would overwrite the warm start that
// mj_step begins from.
void set_physics_state(const mjModel* m, const std::vector<double>& state, mjData* d) {
  const double* x = state.data();
  auto take = [&x](mjtNum* field, int n) {
    std::copy_n(x, n, field);
    x += n;
  };
  d->time = *x++;
  take(d->qpos, m->nq);
  take(d->qvel, m->nv);
  take(d->act, m->na);
  take(d->qacc_warmstart, m->nv);
}

// A stretch of what an actor's env simulated: the state it started from (where a timed window began, or where an
// episode reset), the controls of its steps, and the state it ended in.
struct Piece {
  std::vector<double> start, controls, end;  // controls: nu per step
};

// The actor's env, recording pieces between begin_window() and end_window().
class RecordingEnv final : public es::env::Env {
 public:
  explicit RecordingEnv(std::unique_ptr<es::env::Env> env)
      : env_(std::move(env)), mujoco_(dynamic_cast<const es::env::MujocoEnv&>(*env_)) {}
  const es::env::EnvSpec& spec() const override { return env_->spec(); }
  void reset(es::Rng& rng, std::span<double> obs) override {
    if (recording_) close_piece();
    env_->reset(rng, obs);
    if (recording_) open_piece();
  }
  es::env::StepResult step(std::span<const double> action, std::span<double> obs) override {
    if (recording_) pieces_.back().controls.insert(pieces_.back().controls.end(), action.begin(), action.end());
    return env_->step(action, obs);
  }
  const es::env::MujocoEnv& mujoco() const { return mujoco_; }
  // Reserves room for `steps` steps, so the timed window does not grow the controls of its first piece.
  void begin_window(int64_t steps) {
    recording_ = true;
    open_piece();
    pieces_.back().controls.reserve(static_cast<size_t>(steps * mujoco_.model()->nu));
  }
  void end_window() {
    close_piece();
    recording_ = false;
  }
  std::vector<Piece> take_pieces() { return std::exchange(pieces_, {}); }

 private:
  void open_piece() {
    pieces_.push_back({.start = physics_state(mujoco_.model(), mujoco_.data()), .controls = {}, .end = {}});
  }
  void close_piece() { pieces_.back().end = physics_state(mujoco_.model(), mujoco_.data()); }

  std::unique_ptr<es::env::Env> env_;
  const es::env::MujocoEnv& mujoco_;
  bool recording_ = false;
  std::vector<Piece> pieces_;
};

// What a physics step's cost follows, as means per mj_step: the contacts, the constraint rows (contacts, limits,
// equalities) and the iterations of the constraint solver.
struct PhysicsLoad {
  double contacts = 0, constraints = 0, solver_iterations = 0;
};

// Plain MuJoCo 2.2.2 on one mjData: the model file loaded with mj_loadXML, the env's frame skip, qpos and qvel
// copied into an observation buffer after each step.
class RawSimulation {
 public:
  RawSimulation(const std::string& path, int frame_skip) : frame_skip_(frame_skip) {
    char error[1024] = "";
    model_ = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
    if (model_ == nullptr) throw std::runtime_error("cannot load " + path + ": " + error);
    data_ = mj_makeData(model_);
    obs_.resize(static_cast<size_t>(model_->nq + model_->nv));
  }
  RawSimulation(const RawSimulation&) = delete;
  RawSimulation& operator=(const RawSimulation&) = delete;
  ~RawSimulation() {
    mj_deleteData(data_);
    mj_deleteModel(model_);
  }

  // Uniform random controls in the ctrlrange, restarting from the model's initial state (plain MuJoCo's reset:
  // mj_resetData, mj_forward) every episode_steps steps.
  void random_step(int64_t episode_steps) {
    for (int i = 0; i < model_->nu; ++i) {
      const double* range = model_->actuator_ctrlrange + 2 * i;
      data_->ctrl[i] = rng_.uniform(range[0], range[1]);
    }
    advance();
    if (++steps_ >= episode_steps) {
      mj_resetData(model_, data_);
      mj_forward(model_, data_);
      steps_ = 0;
    }
  }
  // The load of the mj_steps since the last call.
  PhysicsLoad take_load() {
    const double n = std::max<double>(1.0, static_cast<double>(load_steps_));
    const PhysicsLoad mean{load_.contacts / n, load_.constraints / n, load_.solver_iterations / n};
    load_ = {};
    load_steps_ = 0;
    return mean;
  }
  // Steps a piece again from its start state; throws unless it ends exactly where the actor's env did. The start
  // state overwrites all that the next step reads, so the restart is the envs' own (reset_physics), not
  // mj_resetData's 3.2 MB memset, which is not physics the actor has to do.
  void replay(const Piece& piece) {
    es::env::reset_physics(model_, data_);
    set_physics_state(model_, piece.start, data_);
    for (size_t k = 0; k < piece.controls.size(); k += static_cast<size_t>(model_->nu)) {
      std::copy_n(piece.controls.begin() + static_cast<std::ptrdiff_t>(k), model_->nu, data_->ctrl);
      advance();
    }
    if (physics_state(model_, data_) != piece.end)
      throw std::logic_error("a replayed piece did not end where the actor's env did: the replay is not its physics");
  }

 private:
  void advance() {
    for (int i = 0; i < frame_skip_; ++i) {
      mj_step(model_, data_);
      load_.contacts += data_->ncon;
      load_.constraints += data_->nefc;
      load_.solver_iterations += data_->solver_iter;
    }
    load_steps_ += frame_skip_;
    std::copy(data_->qpos, data_->qpos + model_->nq, obs_.begin());
    std::copy(data_->qvel, data_->qvel + model_->nv, obs_.begin() + model_->nq);
  }

  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int frame_skip_;
  es::Rng rng_{0};
  std::vector<double> obs_;
  int64_t steps_ = 0;  // into the random episode
  PhysicsLoad load_;
  int64_t load_steps_ = 0;
};

// Hands the actor one set of weights, version 1, so it acts with the policy (inference + noise) from step one.
class FixedWeights final : public es::PolicySource {
 public:
  explicit FixedWeights(Eigen::Map<const es::Vector> params) : params_(params.data(), params.data() + params.size()) {}
  std::optional<uint64_t> latest(uint64_t have_version, std::vector<float>* params) override {
    if (have_version >= 1) return std::nullopt;
    *params = params_;
    return 1;
  }

 private:
  std::vector<float> params_;
};

constexpr double kConnectWaitS = 30;

class NullSink final : public es::TransitionSink {
 public:
  void add(const es::TransitionBatch&) override {}
};

// One step of es-actor's loop, less its weight polling: when sending, it waits for room in the window before
// each batch.
void actor_step(es::ActorLoop& actor, es::TransitionSink& to, es::ReplaySink* sending) {
  if (sending && actor.between_batches()) sending->wait_for_room();
  actor.step(to);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> envs;
  double seconds = 1.0;
  int repeats = 1;
  int transitions_per_message = 16;
  int num_envs = 1;
  CLI::App app{"actor_bench: ActorLoop env steps/s vs a raw MuJoCo rollout"};
  app.add_option("--env", envs, "Env id (repeatable): Hopper-v2, HalfCheetah-v2, Ant-v2, Humanoid-v2")->required();
  app.add_option("--seconds", seconds, "Timed seconds per env, mode and round")->capture_default_str();
  app.add_option("--repeats", repeats, "Rounds")->capture_default_str();
  app.add_option("--transitions-per-message", transitions_per_message, "The actor's batch (es-actor's default)")
      ->capture_default_str();
  es::ReplaySinkOptions sending;
  app.add_option("--max-transitions-per-message", sending.max_transitions_per_message,
                 "Transitions per message at most, packing batches while the window is whole (es-actor's default)")
      ->capture_default_str();
  app.add_option("--envs", num_envs, "Envs the actor steps in turn, one batched forward pass per round (es-actor's "
                 "--envs)")->capture_default_str()->check(CLI::Range(1, 256));
  std::string policy_path;
  app.add_option("--policy", policy_path, "A run's checkpoints/policy.bin (one --env): time the actor acting with it "
                 "too, in the same rounds as with a freshly initialized policy")->check(CLI::ExistingFile);
  std::string replay;
  app.add_option("--replay", replay, "es-replay's actor endpoint: also time the actor sending there (one --env)");
  CLI11_PARSE(app, argc, argv);
  try {
    if (!replay.empty() && envs.size() != 1) throw std::invalid_argument("--replay takes exactly one --env");
    if (!policy_path.empty() && envs.size() != 1) throw std::invalid_argument("--policy takes exactly one --env");
    zmq::context_t context(1);
    std::atomic<bool> stop{false};
    std::unique_ptr<es::ReplaySink> replay_sink;
    struct Setup {
      std::string env;
      const char* policy;  // "fresh" or "trained"
      std::vector<RecordingEnv*> recorders;  // the actor's envs
      std::unique_ptr<RawSimulation> raw, replay;
      std::unique_ptr<es::ActorLoop> actor;
      int64_t raw_n = 0, actor_n = 0, episode_steps = 0;
    };
    std::vector<Setup> setups;
    NullSink sink;
    std::vector<std::pair<std::string, std::string>> cases;  // env id, policy file ("": freshly initialized)
    for (const std::string& id : envs) {
      cases.emplace_back(id, "");
      if (!policy_path.empty()) cases.emplace_back(id, policy_path);
    }
    for (const auto& [id, policy_file] : cases) {
      if (!kModelFiles.contains(id)) throw std::invalid_argument("--env " + id + ": no model file known");
      es::TrainConfig config;  // TD3's defaults: a deterministic 256-256 policy with Gaussian exploration noise
      config.env = id;
      es::finalize(config);
      Setup s{.env = id, .policy = policy_file.empty() ? "fresh" : "trained"};
      std::vector<std::unique_ptr<es::env::Env>> actor_envs;
      for (int e = 0; e < num_envs; ++e) {
        auto env = std::make_unique<RecordingEnv>(es::env::make_env(id, es::env_options(config)));
        s.recorders.push_back(env.get());
        actor_envs.push_back(std::move(env));
      }
      const es::env::EnvSpec spec = actor_envs.front()->spec();
      const es::ActionBox box(spec.action_low, spec.action_high);
      const auto agent = es::make_agent(config, spec.obs_dim, box);
      es::Policy policy = es::make_policy(*agent, box);
      if (!policy_file.empty()) {
        es::PolicyFile trained = es::read_policy_file(policy_file);
        if (trained.env_id != id)
          throw std::invalid_argument(policy_file + " acts in " + trained.env_id + ", not " + id);
        if (trained.policy.num_params() != policy.num_params())
          throw std::invalid_argument(policy_file + " has " + std::to_string(trained.policy.num_params()) +
                                      " parameters, the fresh policy " + std::to_string(policy.num_params()) +
                                      ": their inference would cost differently");
        policy = std::move(trained.policy);
      }
      es::ExplorationConfig exploration = config.exploration;
      exploration.start_steps = 0;
      FixedWeights weights(policy.params());
      s.actor = std::make_unique<es::ActorLoop>(std::move(actor_envs), std::move(policy), exploration,
                                                /*seed=*/1, transitions_per_message);
      s.actor->sync(weights);
      int64_t episodes = 0, steps_in_episodes = 0;
      auto act = [&] {
        for (const es::EpisodeEnd& end : s.actor->step(sink)) {
          ++episodes;
          steps_in_episodes += end.length;
        }
      };
      s.actor_n = es::bench::calibrate(act, seconds);
      if (!replay.empty() && !replay_sink) {
        sending.envs = num_envs;
        replay_sink = std::make_unique<es::ReplaySink>(
            context, replay,
            es::wire::Identity{.role = es::wire::ROLE_ACTOR, .peer_id = "bench-actor", .env_id = id,
                               .obs_dim = spec.obs_dim, .act_dim = spec.act_dim, .algo = config.algo},
            sending, spdlog::stderr_color_mt("bench-actor"), stop);
        replay_sink->connect(kConnectWaitS);  // es-actor waits without limit by default; a benchmark does not
        replay_sink->set_policy_version(1);
      }
      if (replay_sink) {
        auto send = [&] { actor_step(*s.actor, *replay_sink, replay_sink.get()); };
        es::bench::calibrate(send, seconds);  // past the connection's first-message costs
      }
      // With no episode ended in the warm-up, the time limit: the likeliest end of episodes that long.
      s.episode_steps = episodes > 0 ? std::max<int64_t>(1, steps_in_episodes / episodes) : spec.max_episode_steps;
      const std::string model = es::env::model_path(es::env_options(config), kModelFiles.at(id));
      const int frame_skip = s.recorders.front()->mujoco().frame_skip();
      s.raw = std::make_unique<RawSimulation>(model, frame_skip);
      s.replay = std::make_unique<RawSimulation>(model, frame_skip);
      auto raw = [&] { s.raw->random_step(s.episode_steps); };
      s.raw_n = es::bench::calibrate(raw, seconds);
      es::bench::JsonLine()
          .add("env", id)
          .add("policy", s.policy)
          .add("mode", "episode_steps")
          .add("steps", s.episode_steps)
          .print();
      setups.push_back(std::move(s));
    }
    for (int round = 0; round < repeats; ++round) {
      for (Setup& s : setups) {
        auto line = [&](const char* mode, double rate) {
          return es::bench::JsonLine().add("env", s.env).add("policy", s.policy).add("mode", mode).add(
              "steps_per_s", rate);
        };
        auto with_load = [](es::bench::JsonLine json, const PhysicsLoad& load) {
          return json.add("contacts", load.contacts)
              .add("constraints", load.constraints)
              .add("solver_iterations", load.solver_iterations);
        };
        // One actor step is a round: one env step in each env.
        const double actor_steps = static_cast<double>(s.actor_n * num_envs);
        auto timed_window = [&](es::TransitionSink& to, es::ReplaySink* sending) {
          for (RecordingEnv* r : s.recorders) r->begin_window(s.actor_n);
          auto act = [&] { actor_step(*s.actor, to, sending); };
          const double seconds = es::bench::time_loop(act, s.actor_n);
          for (RecordingEnv* r : s.recorders) r->end_window();
          return seconds;
        };
        // The physics of exactly the steps the actor took in the window just timed.
        auto replayed_window = [&] {
          std::vector<Piece> pieces;
          for (RecordingEnv* r : s.recorders) std::ranges::move(r->take_pieces(), std::back_inserter(pieces));
          const auto start = es::bench::Clock::now();
          for (const Piece& piece : pieces) s.replay->replay(piece);
          return es::bench::seconds_since(start);
        };
        auto raw = [&] { s.raw->random_step(s.episode_steps); };
        s.raw->take_load();  // from the calibration's steps
        const double raw_rate = static_cast<double>(s.raw_n) / es::bench::time_loop(raw, s.raw_n);
        with_load(line("raw", raw_rate), s.raw->take_load()).print();
        double replayed_s = 0;
        const auto window = [&](const char* mode, es::TransitionSink& to, es::ReplaySink* sending) {
          const double acting_s = timed_window(to, sending);
          const double same_s = replayed_window();
          replayed_s += same_s;
          return line(mode, actor_steps / acting_s)
              .add("over_raw", actor_steps / acting_s / raw_rate)
              .add("over_same", same_s / acting_s);
        };
        const es::bench::JsonLine noop = window("actor_noop", sink, nullptr);
        std::optional<es::bench::JsonLine> sent;
        if (replay_sink) sent = window("actor_sent", *replay_sink, replay_sink.get());
        with_load(line("raw_actor_trajectories", actor_steps * (replay_sink ? 2 : 1) / replayed_s),
                  s.replay->take_load())
            .print();
        noop.print();
        if (sent) sent->print();
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "actor_bench: error: %s\n", e.what());
    return 1;
  }
}
