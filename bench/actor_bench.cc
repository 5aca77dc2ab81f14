// actor_bench: env steps/s of the real ActorLoop (policy inference, exploration noise, batching; a sink that
// drops the batches) next to a raw MuJoCo rollout of the same model, for each --env. The raw rollout is plain
// MuJoCo 2.2.2: mj_loadXML on our model file, uniform random controls in the ctrlrange, the env's frame skip,
// qpos and qvel copied into an observation buffer — the physics an actor cannot avoid, and nothing else. It
// restarts (mj_resetData + mj_forward) as often as the actor's episodes end, measured while the actor warms up:
// a fallen Humanoid lying in contact costs more per step than a standing one, so a raw rollout that never
// resets would measure another state distribution. The controls matter as much (an untrained policy's nearly
// constant actions make other contacts than uniform random ones), so a third mode, raw_actor_trajectories, steps
// the actor's own trajectories again — the states its episodes started from and the controls it applied, as
// recorded while it warmed up — with the physics alone: exactly the work an actor cannot avoid. Rounds interleave
// the modes; one JSON line per env, mode and round. With --envs N the actor steps N envs in turn, acting for all of
// them in one batched forward pass (es-actor's --envs); its rates count env steps, and its trajectories from every
// env are replayed.
// With --replay (one env), a fourth mode, actor_sent, steps the same ActorLoop into es-actor's ReplaySink, sending
// every batch over ZeroMQ to the es-replay there and reading its acks: es-actor's loop less its weight polling,
// timed in the same rounds as the raw rollouts, so a change in the machine's speed hits every mode alike.

#include <mujoco/mujoco.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <vector>

#include "actor/actor_loop.h"
#include "actor/replay_sink.h"
#include "bench/bench_util.h"
#include "common/env/mujoco_env.h"
#include "learner/agent_factory.h"
#include "learner/train_config.h"

namespace {

// The MJCF file of each benchmarked task (common/env/models/).
const std::map<std::string, std::string> kModelFiles = {{"Hopper-v2", "hopper.xml"},
                                                        {"HalfCheetah-v2", "half_cheetah.xml"},
                                                        {"Ant-v2", "ant.xml"},
                                                        {"Humanoid-v2", "humanoid.xml"}};
// What an actor did with its env: each episode's start state (qpos, qvel) and the controls of its steps.
struct Trajectories {
  struct Episode {
    std::vector<double> qpos, qvel, controls;  // controls: nu per step
  };
  std::vector<Episode> episodes;
};

// The actor's env, recording into a Trajectories while `recording` is set.
class RecordingEnv final : public es::env::Env {
 public:
  RecordingEnv(std::unique_ptr<es::env::Env> env, Trajectories* out)
      : env_(std::move(env)), mujoco_(dynamic_cast<const es::env::MujocoEnv&>(*env_)), out_(out) {}
  const es::env::EnvSpec& spec() const override { return env_->spec(); }
  void reset(es::Rng& rng, std::span<double> obs) override {
    env_->reset(rng, obs);
    if (!recording) return;
    const mjData* d = mujoco_.data();
    const mjModel* m = mujoco_.model();
    out_->episodes.push_back({.qpos = {d->qpos, d->qpos + m->nq}, .qvel = {d->qvel, d->qvel + m->nv}, .controls = {}});
  }
  es::env::StepResult step(std::span<const double> action, std::span<double> obs) override {
    if (recording && !out_->episodes.empty())
      out_->episodes.back().controls.insert(out_->episodes.back().controls.end(), action.begin(), action.end());
    return env_->step(action, obs);
  }
  const es::env::MujocoEnv& mujoco() const { return mujoco_; }
  bool recording = false;

 private:
  std::unique_ptr<es::env::Env> env_;
  const es::env::MujocoEnv& mujoco_;
  Trajectories* out_;
};

class RawRollout {
 public:
  // Random controls, restarting from the model's initial state every episode_steps steps; or, with trajectories,
  // their controls from their start states, one episode after another.
  RawRollout(const std::string& path, int frame_skip, int64_t episode_steps, const Trajectories* trajectories = nullptr)
      : frame_skip_(frame_skip), episode_steps_(episode_steps), trajectories_(trajectories) {
    char error[1024] = "";
    model_ = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
    if (model_ == nullptr) throw std::runtime_error("cannot load " + path + ": " + error);
    data_ = mj_makeData(model_);
    obs_.resize(static_cast<size_t>(model_->nq + model_->nv));
    reset();
  }
  RawRollout(const RawRollout&) = delete;
  RawRollout& operator=(const RawRollout&) = delete;
  ~RawRollout() {
    mj_deleteData(data_);
    mj_deleteModel(model_);
  }

  void step() {
    if (trajectories_) {
      const std::vector<double>& controls = trajectories_->episodes[episode_].controls;
      std::copy_n(controls.begin() + steps_ * model_->nu, model_->nu, data_->ctrl);
    } else {
      for (int i = 0; i < model_->nu; ++i) {
        const double* range = model_->actuator_ctrlrange + 2 * i;
        data_->ctrl[i] = rng_.uniform(range[0], range[1]);
      }
    }
    for (int i = 0; i < frame_skip_; ++i) mj_step(model_, data_);
    std::copy(data_->qpos, data_->qpos + model_->nq, obs_.begin());
    std::copy(data_->qvel, data_->qvel + model_->nv, obs_.begin() + model_->nq);
    if (++steps_ == episode_length()) {
      if (trajectories_) episode_ = (episode_ + 1) % trajectories_->episodes.size();
      reset();
    }
  }

 private:
  int64_t episode_length() const {
    return trajectories_ ? static_cast<int64_t>(trajectories_->episodes[episode_].controls.size()) / model_->nu
                         : episode_steps_;
  }
  void reset() {
    mj_resetData(model_, data_);
    if (trajectories_) {
      const Trajectories::Episode& e = trajectories_->episodes[episode_];
      std::copy(e.qpos.begin(), e.qpos.end(), data_->qpos);
      std::copy(e.qvel.begin(), e.qvel.end(), data_->qvel);
    }
    mj_forward(model_, data_);
    steps_ = 0;
  }

  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int frame_skip_;
  int64_t episode_steps_;
  const Trajectories* trajectories_;
  size_t episode_ = 0;
  es::Rng rng_{0};
  std::vector<double> obs_;
  int64_t steps_ = 0;  // into the episode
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
  app.add_option("--envs", num_envs, "Envs the actor steps in turn, one batched forward pass per round (es-actor's "
                 "--envs)")->capture_default_str()->check(CLI::Range(1, 256));
  std::string replay;
  app.add_option("--replay", replay, "es-replay's actor endpoint: also time the actor sending there (one --env)");
  CLI11_PARSE(app, argc, argv);
  try {
    if (!replay.empty() && envs.size() != 1) throw std::invalid_argument("--replay takes exactly one --env");
    zmq::context_t context(1);
    std::atomic<bool> stop{false};
    std::unique_ptr<es::ReplaySink> replay_sink;
    struct Setup {
      std::string env;
      std::vector<Trajectories> recorded;  // per env of the actor
      std::unique_ptr<Trajectories> trajectories;  // all of them, to replay
      std::unique_ptr<RawRollout> raw, replayed;
      std::unique_ptr<es::ActorLoop> actor;
      int64_t raw_n = 0, replayed_n = 0, actor_n = 0;
    };
    std::vector<Setup> setups;
    NullSink sink;
    for (const std::string& id : envs) {
      if (!kModelFiles.contains(id)) throw std::invalid_argument("--env " + id + ": no model file known");
      es::TrainConfig config;  // TD3's defaults: a deterministic 256-256 policy with Gaussian exploration noise
      config.env = id;
      es::finalize(config);
      Setup s{.env = id, .recorded = std::vector<Trajectories>(static_cast<size_t>(num_envs))};
      std::vector<std::unique_ptr<es::env::Env>> actor_envs;
      std::vector<RecordingEnv*> recorders;
      for (Trajectories& t : s.recorded) {
        auto env = std::make_unique<RecordingEnv>(es::env::make_env(id, es::env_options(config)), &t);
        env->recording = true;  // from the first episode on, which the ActorLoop begins now
        recorders.push_back(env.get());
        actor_envs.push_back(std::move(env));
      }
      const es::env::EnvSpec spec = actor_envs.front()->spec();
      const es::ActionBox box(spec.action_low, spec.action_high);
      const auto agent = es::make_agent(config, spec.obs_dim, box);
      es::ExplorationConfig exploration = config.exploration;
      exploration.start_steps = 0;
      s.actor = std::make_unique<es::ActorLoop>(std::move(actor_envs), es::make_policy(*agent, box), exploration,
                                                /*seed=*/1, transitions_per_message);
      FixedWeights weights(agent->policy_params());
      s.actor->sync(weights);
      int64_t episodes = 0, steps_in_episodes = 0;
      auto act = [&] {
        const auto ends = s.actor->step(sink);
        if (ends.empty()) return;
        episodes += static_cast<int64_t>(ends.size());
        steps_in_episodes = s.actor->steps();
      };
      s.actor_n = es::bench::calibrate(act, seconds);
      if (!replay.empty()) {
        replay_sink = std::make_unique<es::ReplaySink>(
            context, replay,
            es::wire::Identity{.role = es::wire::ROLE_ACTOR, .peer_id = "bench-actor", .env_id = id,
                               .obs_dim = spec.obs_dim, .act_dim = spec.act_dim, .algo = config.algo},
            es::ReplaySinkOptions{.envs = num_envs}, spdlog::stderr_color_mt("bench-actor"), stop);
        replay_sink->connect(kConnectWaitS);  // es-actor waits without limit by default; a benchmark does not
        replay_sink->set_policy_version(1);
        auto send = [&] { s.actor->step(*replay_sink); };
        es::bench::calibrate(send, seconds);  // past the connection's first-message costs
      }
      s.trajectories = std::make_unique<Trajectories>();
      for (size_t e = 0; e < s.recorded.size(); ++e) {
        recorders[e]->recording = false;
        std::vector<Trajectories::Episode>& episodes_of_env = s.recorded[e].episodes;
        // The episode running at the end is cut short: replayed, it would restart sooner than the actor's do.
        if (episodes_of_env.size() > 1) episodes_of_env.pop_back();
        for (auto& episode : episodes_of_env) s.trajectories->episodes.push_back(std::move(episode));
      }
      const int64_t episode_steps =
          episodes > 0 ? std::max<int64_t>(1, steps_in_episodes / episodes) : s.actor->steps();
      const std::string model = es::env::model_path(es::env_options(config), kModelFiles.at(id));
      const int frame_skip = recorders.front()->mujoco().frame_skip();
      s.raw = std::make_unique<RawRollout>(model, frame_skip, episode_steps);
      s.replayed = std::make_unique<RawRollout>(model, frame_skip, episode_steps, s.trajectories.get());
      auto raw = [&] { s.raw->step(); };
      auto replayed = [&] { s.replayed->step(); };
      s.raw_n = es::bench::calibrate(raw, seconds);
      s.replayed_n = es::bench::calibrate(replayed, seconds);
      es::bench::JsonLine().add("env", id).add("mode", "episode_steps").add("steps", episode_steps).print();
      setups.push_back(std::move(s));
    }
    for (int round = 0; round < repeats; ++round) {
      for (Setup& s : setups) {
        auto raw = [&] { s.raw->step(); };
        auto replayed = [&] { s.replayed->step(); };
        auto act = [&] { s.actor->step(sink); };  // es-actor's loop, less its weight polling
        const double raw_rate = static_cast<double>(s.raw_n) / es::bench::time_loop(raw, s.raw_n);
        const double replayed_rate = static_cast<double>(s.replayed_n) / es::bench::time_loop(replayed, s.replayed_n);
        // One actor step is a round: one env step in each env.
        const double actor_steps = static_cast<double>(s.actor_n * num_envs);
        const double actor_rate = actor_steps / es::bench::time_loop(act, s.actor_n);
        es::bench::JsonLine().add("env", s.env).add("mode", "raw").add("steps_per_s", raw_rate).print();
        es::bench::JsonLine()
            .add("env", s.env)
            .add("mode", "raw_actor_trajectories")
            .add("steps_per_s", replayed_rate)
            .print();
        es::bench::JsonLine().add("env", s.env).add("mode", "actor_noop").add("steps_per_s", actor_rate).print();
        if (replay_sink) {
          auto send = [&] { s.actor->step(*replay_sink); };
          const double sent_rate = actor_steps / es::bench::time_loop(send, s.actor_n);
          es::bench::JsonLine().add("env", s.env).add("mode", "actor_sent").add("steps_per_s", sent_rate).print();
        }
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "actor_bench: error: %s\n", e.what());
    return 1;
  }
}
