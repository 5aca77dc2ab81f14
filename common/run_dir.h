#pragma once
// One directory per run, holding everything about it:
//   config.toml   the resolved configuration (every flag, defaults included) — reusable with --config
//   log.txt       the process log
//   eval.csv      one row per evaluation;  train.csv  one row per logging window of updates
//   checkpoints/  final.ckpt (and periodic ones), from which --resume continues

#include <filesystem>
#include <memory>
#include <string>

#include <spdlog/logger.h>

namespace es {

class RunDir {
 public:
  // Creates the directory. Without resume, refuses one that already holds a run (an eval.csv), so a run is never
  // silently overwritten; with resume, requires that it does.
  RunDir(const std::string& path, bool resume);

  const std::filesystem::path& root() const { return root_; }
  std::string file(const std::string& name) const { return (root_ / name).string(); }
  std::string checkpoint(const std::string& name = "final.ckpt") const {
    return (root_ / "checkpoints" / name).string();
  }

 private:
  std::filesystem::path root_;
};

// A logger writing to the terminal (info and up) and to <run>/log.txt (everything).
std::shared_ptr<spdlog::logger> make_run_logger(const RunDir& run, const std::string& name);

}  // namespace es
