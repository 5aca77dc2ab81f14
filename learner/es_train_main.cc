// es-train: the single-process mode. One actor, the replay and the learner in one deterministic process.

#include <csignal>
#include <cstdio>
#include <fstream>

#include <CLI/CLI.hpp>

#include "learner/trainer.h"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

}  // namespace

int main(int argc, char** argv) {
  es::TrainConfig config;
  CLI::App app{"es-train: train an agent with Ensemble-Std critics in a single, deterministic process"};
  es::add_train_flags(app, config);
  // --resume DIR reads DIR/config.toml first, so a resumed run keeps its settings; flags given now still win.
  std::vector<std::string> args(argv + 1, argv + argc);
  for (size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == "--resume") {
      args.insert(args.begin(), {"--config", args[i + 1] + "/config.toml"});
      break;
    }
  std::reverse(args.begin(), args.end());  // CLI11 takes the vector form in reverse order
  try {
    app.parse(args);
    es::finalize(config);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "es-train: error: %s\n", e.what());
    return 2;
  }
  try {
    es::RunDir run(config.run_dir, !config.resume.empty());
    {
      std::ofstream out(run.file("config.toml"));
      out << app.config_to_str(/*default_also=*/true, /*write_description=*/false);
    }
    auto log = es::make_run_logger(run, "es-train");
    es::Trainer trainer(config, run, log);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    trainer.run(g_stop);
    return g_stop.load() ? 130 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "es-train: error: %s\n", e.what());
    return 1;
  }
}
