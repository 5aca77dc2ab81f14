// learner_bench: updates/s and achieved GFLOP/s of the real agents (learner/agent_factory.h) on one random batch,
// outside any test. Each --case is algo:K:obs:act:es_alpha (e.g. td3:2:11:3:0.2, the same spelling as
// bench/torch_peer.py); every case is warmed up, then --repeats rounds time each case once, interleaved, so a
// change in the machine's load hits every case alike. One JSON line per case and round.
//
// --threads sets the learner's threads (Td3Config::threads, among the shared settings make_agent hands on).
// threads_effective is what the agent really got: 1 + the threads that building it started, counted in
// /proc/self/task.
//
// --es-target K times the ES target's own work alone, once per update in TD3: penalized_next_value on a K x 256
// matrix of target values (the std over the K critics, the penalty) next to the plain clipped target that a
// TD3 without ES computes in its place (the minimum over K). Each round times every K, before the cases' rounds;
// one JSON line per K and round, in µs per call.

#include <CLI/CLI.hpp>

#include <algorithm>
#include <filesystem>
#include <iterator>
#include <memory>
#include <sstream>
#include <vector>

#include "bench/bench_util.h"
#include "common/rng.h"
#include "learner/agent_factory.h"
#include "learner/es_target.h"
#include "learner/train_config.h"

namespace {

struct Case {
  std::string name;
  es::TrainConfig config;
  int obs_dim = 0, act_dim = 0;
};

Case parse_case(const std::string& text) {
  std::vector<std::string> f;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ':');) f.push_back(part);
  if (f.size() != 5) throw std::invalid_argument("--case " + text + ": expected algo:K:obs:act:es_alpha");
  Case c{.name = text, .obs_dim = std::stoi(f[2]), .act_dim = std::stoi(f[3])};
  c.config.algo = f[0];
  c.config.td3.critics = std::stoi(f[1]);
  c.config.td3.es.alpha = std::stof(f[4]);
  es::finalize(c.config);  // everything else at the algorithm's defaults: 256-256, batch 256, Adam 3e-4, delay
  return c;
}

// GEMM FLOP of one update of this case, counted from the layer shapes: 2 FLOP per multiply-add; biases,
// activations, the ES target, Adam and Polyak are elementwise and left out. It counts what the algorithm needs
// (what the PyTorch peer computes too), not what an implementation happens to do, so C++ and peer share it:
//   forward                     2·B·in·out per layer
//   parameter gradients         2·B·in·out per layer (dW = dz·xᵀ)
//   input gradients             2·B·in·out per layer above the first; the first layer's too only where the
//                               input's gradient is needed (the action, through the critics, for the actor)
// Per update: the acting network forward on s' (TD3's target actor; SAC's actor sampling a'), K target critics
// forward (REDQ: its subset of M; the whole ensemble's disagreement it measures is logging, not the algorithm),
// K critics forward + parameter + input gradients. Every policy_delay-th update, the actor step: actor
// forward on s, K critics forward + input gradients down to the action, actor parameter + input gradients.
// The actor outputs act (TD3) or 2·act (SAC's mean and log-std). Weight shapes only: bias terms are left out.
double gflop_per_update(const es::TrainConfig& c, int obs_dim, int act_dim) {
  const double b = c.batch_size;
  const auto forward = [&](int in, int out) {
    double flop = 0;
    for (int h : c.td3.hidden) {
      flop += 2 * b * in * h;
      in = h;
    }
    return flop + 2 * b * in * out;
  };
  const double k = c.td3.critics;
  const double targets = c.algo != "td3" && c.sac.target_subset > 0 ? c.sac.target_subset : k;
  const double critic = forward(obs_dim + act_dim, 1);
  const double critic_first = 2 * b * (obs_dim + act_dim) * c.td3.hidden.front();
  const double actor = forward(obs_dim, c.algo == "td3" ? act_dim : 2 * act_dim);
  const double actor_first = 2 * b * obs_dim * c.td3.hidden.front();
  const double critics_step = actor + targets * critic + k * (3 * critic - critic_first);
  const double actor_step = actor + k * 2 * critic + (2 * actor - actor_first);
  return (critics_step + actor_step / c.td3.policy_delay) * 1e-9;
}

int64_t process_threads() {
  return std::distance(std::filesystem::directory_iterator("/proc/self/task"), std::filesystem::directory_iterator());
}

// Random but plausible transitions: normal observations and rewards, actions in the box, 5% terminal.
void fill_random(es::TransitionBatch* batch, int obs_dim, int act_dim, int size, es::Rng& rng) {
  batch->resize(obs_dim, act_dim, size);
  for (float& x : batch->obs.reshaped()) x = static_cast<float>(rng.normal());
  for (float& x : batch->next_obs.reshaped()) x = static_cast<float>(rng.normal());
  for (float& x : batch->action.reshaped()) x = static_cast<float>(rng.uniform(-1, 1));
  for (float& x : batch->reward.reshaped()) x = static_cast<float>(rng.normal());
  for (float& x : batch->terminated.reshaped()) x = rng.uniform(0, 1) < 0.05 ? 1.0f : 0.0f;
  batch->truncated.setZero();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> case_texts;
  int threads = 1;
  double seconds = 1.0;
  int repeats = 1;
  CLI::App app{"learner_bench: updates/s and GFLOP/s of the es-rl agents on a random batch"};
  app.add_option("--case", case_texts, "algo:K:obs:act:es_alpha (repeatable)");
  std::vector<int> es_target_critics;
  app.add_option("--es-target", es_target_critics, "K: time the ES target alone for K critics (repeatable)")
      ->check(CLI::Range(2, 1000));
  app.add_option("--threads", threads, "Threads for the learner")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--seconds", seconds, "Timed seconds per case and round")->capture_default_str();
  app.add_option("--repeats", repeats, "Rounds over all cases")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (case_texts.empty() && es_target_critics.empty()) throw std::invalid_argument("give --case or --es-target");
    struct Setup {
      Case c;
      std::unique_ptr<es::Agent> agent;
      es::TransitionBatch batch;
      int64_t n = 0;
      int64_t threads_effective = 1;
    };
    std::vector<Setup> setups;
    es::Rng rng(0);
    for (const std::string& text : case_texts) {
      Setup s{.c = parse_case(text)};
      s.c.config.td3.threads = threads;
      const std::vector<double> low(s.c.act_dim, -1.0), high(s.c.act_dim, 1.0);
      const int64_t before = process_threads();
      s.agent = es::make_agent(s.c.config, s.c.obs_dim, es::ActionBox(low, high));
      s.threads_effective = 1 + process_threads() - before;  // the caller and the pool's workers
      fill_random(&s.batch, s.c.obs_dim, s.c.act_dim, s.c.config.batch_size, rng);
      setups.push_back(std::move(s));
    }
    for (Setup& s : setups) {
      auto update = [&] { s.agent->update(s.batch); };
      // Whole policy-delay cycles, so every timed run holds the same share of actor steps.
      const int64_t delay = s.c.config.td3.policy_delay;
      s.n = (es::bench::calibrate(update, seconds) + delay - 1) / delay * delay;
    }
    struct EsTargetSetup {
      int critics;
      es::Matrix q_next, next_value;
      int64_t es_n = 0, min_n = 0;
    };
    std::vector<EsTargetSetup> es_targets;
    const es::EsConfig es_config{.alpha = 0.2f};
    for (const int k : es_target_critics) {
      constexpr int kBatch = 256;
      EsTargetSetup t{.critics = k, .q_next = es::Matrix(k, kBatch), .next_value = es::Matrix(1, kBatch)};
      for (float& x : t.q_next.reshaped()) x = static_cast<float>(rng.normal());
      es_targets.push_back(std::move(t));
    }
    // A sink the compiler cannot see through, so neither computation is optimized away.
    volatile float kept = 0.0f;
    auto es_call = [&](EsTargetSetup& t) { kept = kept + es::penalized_next_value(t.q_next, es_config, t.next_value); };
    auto min_call = [&](EsTargetSetup& t) {
      t.next_value = t.q_next.colwise().minCoeff();
      kept = kept + t.next_value(0, 0);
    };
    for (EsTargetSetup& t : es_targets) {
      auto es_fn = [&] { es_call(t); };
      auto min_fn = [&] { min_call(t); };
      t.es_n = es::bench::calibrate(es_fn, seconds);
      t.min_n = es::bench::calibrate(min_fn, seconds);
    }
    for (int round = 0; round < repeats; ++round) {
      for (EsTargetSetup& t : es_targets) {
        auto es_fn = [&] { es_call(t); };
        auto min_fn = [&] { min_call(t); };
        const double es_us = 1e6 * es::bench::time_loop(es_fn, t.es_n) / static_cast<double>(t.es_n);
        const double min_us = 1e6 * es::bench::time_loop(min_fn, t.min_n) / static_cast<double>(t.min_n);
        es::bench::JsonLine()
            .add("es_target_critics", t.critics)
            .add("batch", static_cast<int64_t>(t.q_next.cols()))
            .add("es_us", es_us)
            .add("min_us", min_us)
            .print();
      }
    }
    for (int round = 0; round < repeats; ++round) {
      // Serpentine order (odd rounds backwards), so no case always runs right after the same other one.
      for (size_t i = 0; i < setups.size(); ++i) {
        Setup& s = setups[round % 2 == 0 ? i : setups.size() - 1 - i];
        auto update = [&] { s.agent->update(s.batch); };
        const double rate = static_cast<double>(s.n) / es::bench::time_loop(update, s.n);
        const double gflop = gflop_per_update(s.c.config, s.c.obs_dim, s.c.act_dim);
        es::bench::JsonLine()
            .add("case", s.c.name)
            .add("threads", threads)
            .add("threads_effective", s.threads_effective)
            .add("updates_per_s", rate)
            .add("gflop_per_update", gflop)
            .add("gflop_per_s", rate * gflop)
            .print();
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "learner_bench: error: %s\n", e.what());
    return 1;
  }
}
