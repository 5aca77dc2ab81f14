#pragma once
// One directory per run, holding everything about it:
//   config.toml   the resolved configuration (every flag, defaults included) — reusable with --config
//   log.txt       the process log
//   eval.csv      one row per evaluation;  train.csv  one row per logging window of updates
//   checkpoints/  latest.ckpt, from which --resume continues, and policy.bin, its acting policy alone
//   lock          held (flock) by the process running the run, with its pid: one process per run at a time

#include <filesystem>
#include <memory>
#include <string>

#include <spdlog/logger.h>

namespace es {

class RunDir {
 public:
  // Creates the directory and locks it for this process (copies share the lock, held until the last is gone).
  // Without resume, refuses one that already holds a run (an eval.csv), so a run is never silently overwritten;
  // with resume, requires that it does. Refuses a run another process holds: two writers would mix its files.
  RunDir(const std::string& path, bool resume);

  const std::filesystem::path& root() const { return root_; }
  std::string file(const std::string& name) const { return (root_ / name).string(); }
  std::string checkpoint(const std::string& name) const { return (root_ / "checkpoints" / name).string(); }

 private:
  std::filesystem::path root_;
  std::shared_ptr<const int> lock_;  // the locked file's descriptor, closed (and so unlocked) with the last copy
};

// Locks `file` (flock, created if missing) for this process until the last copy of the result is gone, and
// writes the pid into it. Throws, naming `guarded` and the holder's pid, when another process holds it.
std::shared_ptr<const int> lock_for_this_process(const std::filesystem::path& file, const std::string& guarded);

// A logger writing to the terminal (info and up) and to <run>/log.txt (everything).
std::shared_ptr<spdlog::logger> make_run_logger(const RunDir& run, const std::string& name);
// Writes the error that ends a run to log.txt alone (the program says it on stderr in its own words), so the
// run's log tells why it ended. `log` is one make_run_logger made.
void log_run_error(const spdlog::logger& log, const std::string& what);

}  // namespace es
