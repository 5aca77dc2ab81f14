// es-train: the single-process mode. One actor, the replay and the learner in one deterministic process.

#include <csignal>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>

#include "learner/trainer.h"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

// Errors are reported on one line (MuJoCo's parser messages span several).
void print_error(const char* what) {
  std::string line(what);
  std::replace(line.begin(), line.end(), '\n', ' ');
  std::fprintf(stderr, "es-train: error: %s\n", line.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  es::TrainConfig config;
  CLI::App app{"es-train: train an agent with Ensemble-Std critics in a single, deterministic process"};
  es::add_train_flags(app, config);
  // --resume DIR reads DIR/config.toml first, so a resumed run keeps its settings; flags given now still win.
  std::vector<std::string> args(argv + 1, argv + argc);
  for (size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == "--resume") {
      const std::string config_file = args[i + 1] + "/config.toml";
      if (!std::filesystem::exists(config_file)) {
        print_error(("--resume " + args[i + 1] + ": no run there (no config.toml)").c_str());
        return 2;
      }
      args.insert(args.begin(), {"--config", config_file});
      break;
    }
  std::reverse(args.begin(), args.end());  // CLI11 takes the vector form in reverse order
  try {
    app.parse(args);
    es::finalize(config);
    // Make the env once before anything touches the disk, so a bad --env or model file leaves no run dir behind.
    es::env::make_env(config.env, {.model_dir = config.model_dir, .contact_forces = config.contact_forces});
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    print_error(e.what());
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
    print_error(e.what());
    return 1;
  }
}
