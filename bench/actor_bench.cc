// actor_bench: env steps/s of the real ActorLoop (policy inference, exploration noise, batching; a sink that
// drops the batches) next to a raw MuJoCo rollout of the same model, for each --env. The raw rollout is plain
// MuJoCo 2.2.2: mj_loadXML on our model file, uniform random controls in the ctrlrange, the env's frame skip,
// qpos and qvel copied into an observation buffer — the physics an actor cannot avoid, and nothing else. It
// restarts (mj_resetData + mj_forward) as often as the actor's episodes end, measured while the actor warms up:
// a fallen Humanoid lying in contact costs more per step than a standing one, so a raw rollout that never
// resets would measure another state distribution. Rounds interleave the two modes; one JSON line per env, mode
// and round.
// (Sending to a real es-replay is measured by replay_bench watch-actor with the real es-actor.)

#include <mujoco/mujoco.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <map>
#include <memory>
#include <vector>

#include "actor/actor_loop.h"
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
class RawRollout {
 public:
  RawRollout(const std::string& path, int frame_skip, int64_t episode_steps)
      : frame_skip_(frame_skip), episode_steps_(episode_steps) {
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
    for (int i = 0; i < model_->nu; ++i) {
      const double* range = model_->actuator_ctrlrange + 2 * i;
      data_->ctrl[i] = rng_.uniform(range[0], range[1]);
    }
    for (int i = 0; i < frame_skip_; ++i) mj_step(model_, data_);
    std::copy(data_->qpos, data_->qpos + model_->nq, obs_.begin());
    std::copy(data_->qvel, data_->qvel + model_->nv, obs_.begin() + model_->nq);
    if (++steps_ % episode_steps_ == 0) reset();
  }

 private:
  void reset() {
    mj_resetData(model_, data_);
    mj_forward(model_, data_);
  }

  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int frame_skip_;
  int64_t episode_steps_;
  es::Rng rng_{0};
  std::vector<double> obs_;
  int64_t steps_ = 0;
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
  CLI::App app{"actor_bench: ActorLoop env steps/s vs a raw MuJoCo rollout"};
  app.add_option("--env", envs, "Env id (repeatable): Hopper-v2, HalfCheetah-v2, Ant-v2, Humanoid-v2")->required();
  app.add_option("--seconds", seconds, "Timed seconds per env, mode and round")->capture_default_str();
  app.add_option("--repeats", repeats, "Rounds")->capture_default_str();
  app.add_option("--transitions-per-message", transitions_per_message, "The actor's batch (es-actor's default)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    struct Setup {
      std::string env;
      std::unique_ptr<RawRollout> raw;
      std::unique_ptr<es::ActorLoop> actor;
      int64_t raw_n = 0, actor_n = 0;
    };
    std::vector<Setup> setups;
    NullSink sink;
    for (const std::string& id : envs) {
      if (!kModelFiles.contains(id)) throw std::invalid_argument("--env " + id + ": no model file known");
      es::TrainConfig config;  // TD3's defaults: a deterministic 256-256 policy with Gaussian exploration noise
      config.env = id;
      es::finalize(config);
      auto env = es::env::make_env(id, es::env_options(config));
      const int frame_skip = dynamic_cast<const es::env::MujocoEnv&>(*env).frame_skip();
      const es::env::EnvSpec spec = env->spec();
      const es::ActionBox box(spec.action_low, spec.action_high);
      const auto agent = es::make_agent(config, spec.obs_dim, box);
      es::ExplorationConfig exploration = config.exploration;
      exploration.start_steps = 0;
      Setup s{.env = id,
              .actor = std::make_unique<es::ActorLoop>(std::move(env), es::make_policy(*agent, box), exploration,
                                                       /*seed=*/1, transitions_per_message)};
      FixedWeights weights(agent->policy_params());
      s.actor->sync(weights);
      int64_t episodes = 0, steps_in_episodes = 0;
      auto act = [&] {
        if (!s.actor->step(sink)) return;
        ++episodes;
        steps_in_episodes = s.actor->steps();
      };
      s.actor_n = es::bench::calibrate(act, seconds);
      const int64_t episode_steps =
          episodes > 0 ? std::max<int64_t>(1, steps_in_episodes / episodes) : s.actor->steps();
      s.raw = std::make_unique<RawRollout>(es::env::model_path(es::env_options(config), kModelFiles.at(id)),
                                           frame_skip, episode_steps);
      auto raw = [&] { s.raw->step(); };
      s.raw_n = es::bench::calibrate(raw, seconds);
      es::bench::JsonLine().add("env", id).add("mode", "episode_steps").add("steps", episode_steps).print();
      setups.push_back(std::move(s));
    }
    for (int round = 0; round < repeats; ++round) {
      for (Setup& s : setups) {
        auto raw = [&] { s.raw->step(); };
        auto act = [&] { s.actor->step(sink); };  // es-actor's loop, less its weight polling
        const double raw_rate = static_cast<double>(s.raw_n) / es::bench::time_loop(raw, s.raw_n);
        const double actor_rate = static_cast<double>(s.actor_n) / es::bench::time_loop(act, s.actor_n);
        es::bench::JsonLine().add("env", s.env).add("mode", "raw").add("steps_per_s", raw_rate).print();
        es::bench::JsonLine().add("env", s.env).add("mode", "actor_noop").add("steps_per_s", actor_rate).print();
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "actor_bench: error: %s\n", e.what());
    return 1;
  }
}
