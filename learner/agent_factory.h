#pragma once
// Builds the agent a config names, and the Policy that acts with that agent's published weights.

#include <memory>

#include "common/policy.h"
#include "learner/agent.h"
#include "learner/train_config.h"

namespace es {

std::unique_ptr<Agent> make_agent(const TrainConfig& config, int obs_dim, const ActionBox& box);
Policy make_policy(const Agent& agent, const ActionBox& box);

}  // namespace es
