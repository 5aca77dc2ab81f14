#include "common/run_dir.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace es {

// flock, not fcntl locks: those a process holds are dropped when it closes any descriptor of the file.
std::shared_ptr<const int> lock_for_this_process(const std::filesystem::path& file, const std::string& guarded) {
  const std::string path = file.string();
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    if (err != EWOULDBLOCK) throw std::runtime_error(path + ": cannot lock: " + std::strerror(err));
    std::string holder;
    std::getline(std::ifstream(path) >> std::ws, holder);
    throw std::runtime_error(guarded + " is in use by another process" +
                             (holder.empty() ? "" : " (pid " + holder + ")") + ": one process at a time");
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::write(fd, pid.data(), pid.size()) != static_cast<ssize_t>(pid.size())) {
    ::close(fd);
    throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  }
  return std::shared_ptr<const int>(new int(fd), [](const int* f) {
    ::close(*f);
    delete f;
  });
}

RunDir::RunDir(const std::string& path, bool resume) : root_(path) {
  const bool has_run = std::filesystem::exists(root_ / "eval.csv");
  if (resume && !has_run) throw std::runtime_error("--resume " + path + ": no run there (no eval.csv)");
  if (!resume && has_run)
    throw std::runtime_error("--run-dir " + path + " already holds a run; pass --resume " + path +
                             " to continue it, or choose another --run-dir");
  std::filesystem::create_directories(root_ / "checkpoints");
  lock_ = lock_for_this_process(root_ / "lock", root_.string());
}

std::shared_ptr<spdlog::logger> make_run_logger(const RunDir& run, const std::string& name) {
  auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  console->set_level(spdlog::level::info);
  auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(run.file("log.txt"), /*truncate=*/false);
  file->set_level(spdlog::level::debug);
  auto logger = std::make_shared<spdlog::logger>(name, spdlog::sinks_init_list{console, file});
  logger->set_level(spdlog::level::debug);
  logger->flush_on(spdlog::level::info);
  return logger;
}

void log_run_error(const spdlog::logger& log, const std::string& what) {
  const auto& file = log.sinks().back();  // make_run_logger's second sink
  file->log(spdlog::details::log_msg(log.name(), spdlog::level::err, what));
  file->flush();
}

}  // namespace es
