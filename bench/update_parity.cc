// update_parity: runs es-rl's Td3 or Sac on fixed random batches and writes everything a second implementation
// needs to replay the same updates: the initial networks, each batch, the N(0, 1) draws each update consumes
// (TD3's target smoothing noise; SAC's ε for a' ~ π(s') and for the actor's ã ~ π(s)), each update's losses and
// the final networks. bench/update_parity.py repeats the updates in PyTorch and reports the differences. SAC with
// --target-subset M and --policy-delay G is REDQ: each update's M target critics are written too.
//
// File layout (little-endian): int32 algo (0 td3, 1 sac), obs, act, K, B, N, H1, H2, actor critics, policy delay,
// target subset M; float32 es_alpha, policy_noise; then float32 arrays: low[act], high[act], actor params, K critic
// params, then per update obs, action, reward, next_obs, terminated, and the draws (td3: act × B; sac: 2 × act × B),
// each column-major, features × B, and for sac M int32 critic indices; then per update critic_loss and actor_loss
// (NaN when skipped); then the final actor, K critics, K target critics, and for sac log α. (TD3's actor target is
// checked through the later updates' targets.)

#include <CLI/CLI.hpp>

#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "common/rng.h"
#include "learner/sac.h"
#include "learner/td3.h"

namespace {

void put(std::ofstream& out, const float* data, Eigen::Index n) {
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(sizeof(float) * n));
}
void put(std::ofstream& out, const es::Matrix& m) { put(out, m.data(), m.size()); }
void put(std::ofstream& out, Eigen::Map<const es::Vector> v) { put(out, v.data(), v.size()); }

// The agent's generator as it stands now, read back from its checkpoint: Td3::save and Sac::save both begin with
// the update count and then the Rng. Drawing from the copy gives the normals the next update will draw.
es::Rng agent_rng(const es::Agent& agent) {
  std::stringstream state;
  es::BinaryWriter w(state);
  agent.save(w);
  es::BinaryReader r(state, "agent state");
  r.pod<int64_t>("updates");
  es::Rng rng;
  rng.load(r);
  return rng;
}

// Both agents draw their normals one per matrix entry in storage order (column-major, act × B).
es::Matrix normals(es::Rng& rng, int rows, int cols) {
  es::Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.normal());
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Writes es-rl TD3 or SAC updates on random batches for bench/update_parity.py"};
  std::string algo = "td3";
  int obs_dim = 17, act_dim = 6, batch = 256, updates = 6, critics = 2, actor_critics = 0, target_subset = 0;
  int policy_delay = -1;
  uint64_t seed = 1;
  float half_range = 1.0f, es_alpha = 0.0f, policy_noise = es::Td3Config{}.policy_noise;
  std::string out_path;
  app.add_option("--algo", algo)->check(CLI::IsMember({"td3", "sac"}))->capture_default_str();
  app.add_option("--obs-dim", obs_dim)->capture_default_str();
  app.add_option("--act-dim", act_dim)->capture_default_str();
  app.add_option("--batch", batch)->capture_default_str();
  app.add_option("--updates", updates)->capture_default_str();
  app.add_option("--critics", critics)->capture_default_str();
  app.add_option("--es-alpha", es_alpha)->capture_default_str();
  app.add_option("--actor-critics", actor_critics, "td3: 0 all K, 1 Q1")->capture_default_str();
  app.add_option("--policy-noise", policy_noise, "td3")->capture_default_str();
  app.add_option("--policy-delay", policy_delay, "sac: critic updates per actor update, -1 SAC's 1 (REDQ: 20)")
      ->capture_default_str();
  app.add_option("--target-subset", target_subset, "sac: critics in the target minimum, 0 all (REDQ: 2)")
      ->capture_default_str();
  app.add_option("--half-range", half_range, "action box [−h, h] in every dimension")->capture_default_str();
  app.add_option("--seed", seed)->capture_default_str();
  app.add_option("--out", out_path)->required();
  CLI11_PARSE(app, argc, argv);

  const bool sac = algo == "sac";
  const std::vector<double> low(act_dim, -half_range), high(act_dim, half_range);
  const es::ActionBox box(low, high);
  std::unique_ptr<es::Agent> agent;
  const es::CriticEnsemble* ensemble = nullptr;
  std::vector<int> hidden;
  if (sac) {
    es::SacConfig config;
    config.critics = critics;
    config.es.alpha = es_alpha;
    config.target_subset = target_subset;
    if (policy_delay > 0) config.policy_delay = policy_delay;
    policy_delay = config.policy_delay;
    auto s = std::make_unique<es::Sac>(obs_dim, box, config, seed);
    ensemble = &s->critics();
    hidden = config.hidden;
    agent = std::move(s);
    actor_critics = 0;
    policy_noise = 0.0f;
  } else {
    es::Td3Config config;
    config.critics = critics;
    config.es.alpha = es_alpha;
    config.actor_critics = actor_critics;
    config.policy_noise = policy_noise;
    policy_delay = config.policy_delay;
    target_subset = 0;
    auto t = std::make_unique<es::Td3>(obs_dim, box, config, seed);
    ensemble = &t->critics();
    hidden = config.hidden;
    agent = std::move(t);
  }

  std::ofstream out(out_path, std::ios::binary);
  const int32_t header[] = {sac ? 1 : 0, obs_dim, act_dim, critics, batch, updates, hidden[0], hidden[1],
                            actor_critics, policy_delay, target_subset};
  out.write(reinterpret_cast<const char*>(header), sizeof(header));
  for (const float f : {es_alpha, policy_noise}) out.write(reinterpret_cast<const char*>(&f), sizeof(float));
  put(out, box.low);
  put(out, box.high);
  put(out, agent->policy_params());
  for (int k = 0; k < critics; ++k) put(out, ensemble->critic(k).params());

  // Observations of unit scale, actions inside the box, rewards of a few units, one transition in ten terminal.
  es::Rng rng(seed + 1);
  std::vector<float> stats;
  std::vector<int> pool(static_cast<size_t>(critics)), subset;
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
    // In the order Sac::update draws them: a' ~ π(s'), the target subset, ã ~ π(s).
    es::Rng draws = agent_rng(*agent);
    put(out, normals(draws, act_dim, batch));
    if (sac) {
      es::random_subset(target_subset, draws, &pool, &subset);
      put(out, normals(draws, act_dim, batch));
      const std::vector<int32_t> indices(subset.begin(), subset.end());
      out.write(reinterpret_cast<const char*>(indices.data()),
                static_cast<std::streamsize>(sizeof(int32_t) * indices.size()));
    }
    const es::UpdateStats s = agent->update(b);
    stats.insert(stats.end(), {s.critic_loss, s.actor_loss});
  }
  put(out, stats.data(), static_cast<Eigen::Index>(stats.size()));
  put(out, agent->policy_params());
  for (int k = 0; k < critics; ++k) put(out, ensemble->critic(k).params());
  for (int k = 0; k < critics; ++k) put(out, ensemble->target(k).params());
  if (sac) {
    const float log_alpha = std::log(static_cast<const es::Sac&>(*agent).alpha());
    put(out, &log_alpha, 1);
  }
  if (!out) {
    std::cerr << "update_parity: cannot write " << out_path << "\n";
    return 1;
  }
  return 0;
}
