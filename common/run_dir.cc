#include "common/run_dir.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <stdexcept>

namespace es {

RunDir::RunDir(const std::string& path, bool resume) : root_(path) {
  const bool has_run = std::filesystem::exists(root_ / "eval.csv");
  if (resume && !has_run) throw std::runtime_error("--resume " + path + ": no run there (no eval.csv)");
  if (!resume && has_run)
    throw std::runtime_error("--run-dir " + path + " already holds a run; pass --resume " + path +
                             " to continue it, or choose another --run-dir");
  std::filesystem::create_directories(root_ / "checkpoints");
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

}  // namespace es
