#pragma once
// Builds the agent a config names, and the Policy that acts with that agent's published weights.

#include <memory>

#include "common/policy.h"
#include "learner/agent.h"
#include "learner/train_config.h"

namespace es {

std::unique_ptr<Agent> make_agent(const TrainConfig& config, int obs_dim, const ActionBox& box);
// The acting policy of the agent; throws TrainingDiverged (learner/divergence.h) when its weights are not finite.
Policy make_policy(const Agent& agent, const ActionBox& box);
// REDQ's default target entropy for a task (MBPO's table: Hopper −1, HalfCheetah −3, Walker2d −3, Ant −4,
// Humanoid −2), −act_dim for any other.
float mbpo_target_entropy(const std::string& env_id, int act_dim);

}  // namespace es
