#include "learner/checkpoint.h"

#include <filesystem>

#include "common/env_digest.h"

namespace es {

void write_checkpoint(const std::string& path, const CheckpointFormat& format, const TrainConfig& config,
                      uint32_t env_digest, double wall_s, const std::function<void(BinaryWriter&)>& write_parts) {
  write_framed_file(path, format.magic, format.version, [&](BinaryWriter& w) {
    w.string(config.env);
    w.string(config.algo);
    w.pod<uint32_t>(env_digest);
    w.pod<double>(wall_s);
    write_parts(w);
  });
}

double read_checkpoint(const std::string& path, const CheckpointFormat& format, const TrainConfig& config,
                       uint32_t env_digest, spdlog::logger& log,
                       const std::function<void(BinaryReader&, uint32_t version)>& read_parts) {
  double wall_s = 0;
  read_framed_file(path, format.magic, format.oldest, format.version, [&](BinaryReader& r, uint32_t version) {
    const std::string env = r.string("env id");
    const std::string algo = r.string("algo");
    if (env != config.env || algo != config.algo)
      r.fail("checkpoint is " + algo + " on " + env + ", this run is " + config.algo + " on " + config.env);
    const uint32_t saved = version >= format.digest_since ? r.pod<uint32_t>("env digest") : 0;
    if (digests_differ(saved, env_digest)) {
      const std::string change = env_change("the checkpoint", saved, env_digest);
      if (!config.accept_env_change)
        r.fail(change + ": resume with --accept-env-change to go on anyway, or restore the env it was trained on");
      log.warn("{}: going on (--accept-env-change)", change);
    }
    wall_s = r.pod<double>("wall time");
    read_parts(r, version);
  });
  return wall_s;
}

bool resumes_from_checkpoint(const TrainConfig& config, const std::string& path, spdlog::logger& log) {
  if (config.resume.empty()) return false;
  if (std::filesystem::exists(path)) return true;
  log.warn(
      "--resume {}: no checkpoint yet ({}): the run died before its first, so it starts again from step 0, "
      "its CSVs afresh",
      config.resume, path);
  return false;
}

}  // namespace es
