// es-train: the single-process mode. One actor, the replay and the learner in one deterministic process; with
// --dataset, the offline mode: the learner alone on a fixed dataset.

#include "common/error_line.h"
#include "learner/command_line.h"
#include "learner/divergence.h"
#include "learner/offline_trainer.h"
#include "learner/trainer.h"

int main(int argc, char** argv) {
  es::TrainConfig config;
  CLI::App app{"es-train: train an agent with Ensemble-Std critics in a single, deterministic process"};
  es::add_train_flags(app, config);
  if (const auto exit_code = es::parse_command_line(app, config, argc, argv, "es-train")) return *exit_code;
  std::shared_ptr<spdlog::logger> log;
  try {
    es::RunDir run(config.run_dir, !config.resume.empty());
    log = es::make_run_logger(run, "es-train");
    // config.toml is written once the trainer has accepted the run (a resume's checkpoint included): a refused
    // --resume with other flags must leave the run as it was.
    const auto train = [&](auto&& trainer) {
      es::write_config(run, app);
      const std::atomic<bool>& stop = es::stop_on_signals();
      trainer.run(stop);
      return stop.load() ? 130 : 0;
    };
    if (config.dataset.empty()) return train(es::Trainer(config, run, log));
    return train(es::OfflineTrainer(config, run, log));
  } catch (const std::exception& e) {
    es::print_error("es-train", e.what());
    if (log) es::log_run_error(*log, e.what());
    return es::failure_exit_status(e);
  }
}
