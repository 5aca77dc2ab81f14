#pragma once
// The paper's evaluation protocol: run the deterministic policy (no exploration noise) for a number of whole
// episodes on a separate env whose resets come from a fixed seed (TD3's eval seed = seed + 100), so every
// evaluation of a run starts from the same states.

#include <cstdint>

#include "common/env/env.h"
#include "common/policy.h"

namespace es {

struct EvalResult {
  double return_mean = 0.0;
  double return_std = 0.0;  // population std over the episodes
  double length_mean = 0.0;
};

EvalResult evaluate(env::Env& env, Policy& policy, int episodes, uint64_t seed);

}  // namespace es
