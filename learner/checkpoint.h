#pragma once
// checkpoints/latest.ckpt of a run, as es-train and es-learner write it: one framed file (common/binary_io.h)
// whose payload opens with the run's identity (env id, algorithm, env digest) and its wall time so far, followed by
// the parts the mode owns (es-train: agent, replay and actor; es-learner: agent and fleet counters). Each mode has
// a magic of its own, so neither resumes the other's checkpoint, and a checkpoint of another env or algorithm is
// refused naming both; one of another env digest (the env's model file, options or MuJoCo build changed) too,
// unless --accept-env-change, which logs it.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include <spdlog/logger.h>

#include "common/binary_io.h"
#include "learner/train_config.h"

namespace es {

struct CheckpointFormat {
  std::string_view magic;  // 8 bytes at most
  uint32_t version;        // the one written
  uint32_t oldest;         // the oldest still read
  uint32_t digest_since;   // the first version that holds the env digest
};

// env_digest: env::EnvSpec::digest of the run's env.
void write_checkpoint(const std::string& path, const CheckpointFormat& format, const TrainConfig& config,
                      uint32_t env_digest, double wall_s, const std::function<void(BinaryWriter&)>& write_parts);
// Checks the identity against config and env_digest, hands the parts and the file's version to read_parts and
// returns the saved wall time. Throws std::runtime_error naming the path and the problem.
double read_checkpoint(const std::string& path, const CheckpointFormat& format, const TrainConfig& config,
                       uint32_t env_digest, spdlog::logger& log,
                       const std::function<void(BinaryReader&, uint32_t version)>& read_parts);
// Whether the run continues from the checkpoint at path: a --resume with one written. A run that died before its
// first checkpoint has none; resumed, it starts again from step 0 in its directory (its CSVs afresh), and `log`
// says so.
bool resumes_from_checkpoint(const TrainConfig& config, const std::string& path, spdlog::logger& log);

}  // namespace es
