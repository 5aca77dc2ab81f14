// td3_parity: runs es-rl's Td3 on fixed random batches and writes everything a second implementation needs to
// replay the same updates: the initial actor and critics, each batch, each update's losses and the final weights.
// bench/td3_parity.py reads the file, repeats the updates in PyTorch and reports the differences. Target smoothing
// noise is off (--policy-noise 0) by default so that both sides see the same target actions.
//
// File layout (little-endian): int32 obs, act, K, B, N, H1, H2, actor critics, float32 es_alpha, then float32 arrays:
// low[act], high[act], actor params, K critic params, then per update obs, action, reward, next_obs, terminated
// (each column-major, features × B), then per update critic_loss and actor_loss (NaN when skipped); then the
// final actor, K critics and K target critics. (The actor target is checked through the later updates' targets.)

#include <CLI/CLI.hpp>

#include <fstream>
#include <iostream>

#include "common/rng.h"
#include "learner/td3.h"

namespace {

void put(std::ofstream& out, const float* data, Eigen::Index n) {
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(sizeof(float) * n));
}
void put(std::ofstream& out, const es::Matrix& m) { put(out, m.data(), m.size()); }
void put(std::ofstream& out, Eigen::Map<const es::Vector> v) { put(out, v.data(), v.size()); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Writes es-rl TD3 updates on random batches for bench/td3_parity.py"};
  int obs_dim = 17, act_dim = 6, batch = 256, updates = 6;
  uint64_t seed = 1;
  float half_range = 1.0f;
  std::string out_path;
  es::Td3Config config;
  config.policy_noise = 0.0f;
  app.add_option("--obs-dim", obs_dim)->capture_default_str();
  app.add_option("--act-dim", act_dim)->capture_default_str();
  app.add_option("--batch", batch)->capture_default_str();
  app.add_option("--updates", updates)->capture_default_str();
  app.add_option("--critics", config.critics)->capture_default_str();
  app.add_option("--es-alpha", config.es.alpha)->capture_default_str();
  app.add_option("--actor-critics", config.actor_critics, "0: all K, 1: Q1")->capture_default_str();
  app.add_option("--policy-noise", config.policy_noise)->capture_default_str();
  app.add_option("--half-range", half_range, "action box [−h, h] in every dimension")->capture_default_str();
  app.add_option("--seed", seed)->capture_default_str();
  app.add_option("--out", out_path)->required();
  CLI11_PARSE(app, argc, argv);

  const std::vector<double> low(act_dim, -half_range), high(act_dim, half_range);
  const es::ActionBox box(low, high);
  es::Td3 agent(obs_dim, box, config, seed);
  std::ofstream out(out_path, std::ios::binary);
  const int32_t header[] = {obs_dim, act_dim, config.critics, batch, updates, config.hidden[0], config.hidden[1],
                           config.actor_critics};
  out.write(reinterpret_cast<const char*>(header), sizeof(header));
  out.write(reinterpret_cast<const char*>(&config.es.alpha), sizeof(float));
  put(out, box.low);
  put(out, box.high);
  put(out, agent.policy_params());
  for (int k = 0; k < config.critics; ++k) put(out, agent.critics().critic(k).params());

  // Observations of unit scale, actions inside the box, rewards of a few units, one transition in ten terminal.
  es::Rng rng(seed + 1);
  std::vector<float> stats;
  for (int u = 0; u < updates; ++u) {
    es::TransitionBatch b;
    b.resize(obs_dim, act_dim, batch);
    for (float* m : {b.obs.data(), b.next_obs.data()})
      for (Eigen::Index i = 0; i < b.obs.size(); ++i) m[i] = static_cast<float>(rng.normal());
    for (Eigen::Index i = 0; i < b.action.size(); ++i)
      b.action.data()[i] = static_cast<float>(rng.uniform(-half_range, half_range));
    for (Eigen::Index j = 0; j < batch; ++j) {
      b.reward(0, j) = static_cast<float>(2.0 * rng.normal() + 1.0);
      b.terminated(0, j) = rng.uniform(0.0, 1.0) < 0.1 ? 1.0f : 0.0f;
      b.truncated(0, j) = 0.0f;
    }
    for (const es::Matrix* m : {&b.obs, &b.action, &b.reward, &b.next_obs, &b.terminated}) put(out, *m);
    const es::UpdateStats s = agent.update(b);
    stats.insert(stats.end(), {s.critic_loss, s.actor_loss});
  }
  put(out, stats.data(), static_cast<Eigen::Index>(stats.size()));
  put(out, agent.policy_params());
  for (int k = 0; k < config.critics; ++k) put(out, agent.critics().critic(k).params());
  for (int k = 0; k < config.critics; ++k) put(out, agent.critics().target(k).params());
  if (!out) {
    std::cerr << "td3_parity: cannot write " << out_path << "\n";
    return 1;
  }
  return 0;
}
