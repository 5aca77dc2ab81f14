#include "learner/agent_factory.h"

#include <stdexcept>

#include "common/rng.h"
#include "learner/divergence.h"

namespace es {

std::unique_ptr<Agent> make_agent(const TrainConfig& config, int obs_dim, const ActionBox& box) {
  // The agent's stream is derived from the run seed, apart from the env, sampler and eval streams.
  const uint64_t seed = Rng::derive(config.seed, /*stream=*/1).next_u64();
  if (config.algo == "td3" || config.algo == "td3bc" || config.algo == "cql")
    return std::make_unique<Td3>(obs_dim, box, config.td3, seed);
  if (config.algo == "sac" || config.algo == "sacbc" || config.algo == "redq" || config.algo == "mcq") {
    SacConfig sac = config.sac;
    const Td3Config& shared = config.td3;
    sac.critics = shared.critics;
    sac.hidden = shared.hidden;
    sac.actor_lr = shared.actor_lr;
    sac.critic_lr = shared.critic_lr;
    sac.gamma = shared.gamma;
    sac.tau = shared.tau;
    sac.policy_delay = shared.policy_delay;
    sac.bc_alpha = shared.bc_alpha;
    sac.cql = shared.cql;
    sac.es = shared.es;
    sac.threads = shared.threads;
    if (config.algo == "redq" && sac.target_entropy == 0.0f)
      sac.target_entropy = mbpo_target_entropy(config.env, box.dim());
    return std::make_unique<Sac>(obs_dim, box, sac, seed);
  }
  throw std::invalid_argument("--algo " + config.algo +
                              ": unknown algorithm (known: td3, sac, redq, td3bc, sacbc, cql, mcq)");
}

float mbpo_target_entropy(const std::string& env_id, int act_dim) {
  // REDQ's target entropies (from MBPO), keyed by task family; −|A| elsewhere.
  const std::pair<const char*, float> table[] = {
      {"Hopper", -1.0f}, {"HalfCheetah", -3.0f}, {"Walker2d", -3.0f}, {"Ant", -4.0f}, {"Humanoid-", -2.0f}};
  for (const auto& [prefix, value] : table)
    if (env_id.rfind(prefix, 0) == 0) return value;
  return -static_cast<float>(act_dim);
}

Policy make_policy(const Agent& agent, const ActionBox& box) {
  Policy policy(agent.policy_spec(), box);
  const auto params = finite_policy_params(agent);
  policy.set_params({params.data(), static_cast<size_t>(params.size())});
  return policy;
}

}  // namespace es
