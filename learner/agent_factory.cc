#include "learner/agent_factory.h"

#include <stdexcept>

#include "common/rng.h"

namespace es {

std::unique_ptr<Agent> make_agent(const TrainConfig& config, int obs_dim, const ActionBox& box) {
  // The agent's stream is derived from the run seed, apart from the env, sampler and eval streams.
  const uint64_t seed = Rng::derive(config.seed, /*stream=*/1).next_u64();
  if (config.algo == "td3") return std::make_unique<Td3>(obs_dim, box, config.td3, seed);
  throw std::invalid_argument("--algo " + config.algo + ": unknown algorithm (known: td3)");
}

Policy make_policy(const Agent& agent, const ActionBox& box) {
  Policy policy(agent.policy_spec(), box);
  const auto params = agent.policy_params();
  policy.set_params({params.data(), static_cast<size_t>(params.size())});
  return policy;
}

}  // namespace es
