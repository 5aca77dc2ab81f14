#include "learner/command_line.h"

#include <signal.h>  // sigaction

#include <algorithm>
#include <filesystem>
#include <vector>

#include "common/binary_io.h"
#include "common/error_line.h"

namespace es {
namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

CLI::Validator bound(bool allow_zero) {
  const std::string rule = allow_zero ? "must be >= 0" : "must be > 0";
  return CLI::Validator(
      [allow_zero, rule](const std::string& text) -> std::string {
        double value = 0;
        if (!CLI::detail::lexical_cast(text, value)) return "not a number: " + text;
        const bool ok = allow_zero ? value >= 0 : value > 0;  // false for NaN either way
        return ok ? std::string() : rule + ", got " + text;
      },
      allow_zero ? "NONNEGATIVE" : "POSITIVE");
}

}  // namespace

CLI::Validator positive() { return bound(false); }
CLI::Validator non_negative() { return bound(true); }

std::optional<int> parse_command_line(CLI::App& app, TrainConfig& config, int argc, char** argv,
                                      const std::string& program) {
  std::vector<std::string> args(argv + 1, argv + argc);
  for (size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == "--resume") {
      const std::string config_file = args[i + 1] + "/config.toml";
      if (!std::filesystem::exists(config_file)) {
        print_error(program, "--resume " + args[i + 1] + ": no run there (no config.toml)");
        return 2;
      }
      args.insert(args.begin(), {"--config", config_file});
      break;
    }
  std::reverse(args.begin(), args.end());  // CLI11 takes the vector form in reverse order
  try {
    app.parse(args);
    finalize(config);
    env::make_env(config.env, env_options(config));
    if (!config.dataset.empty() && program != "es-train")
      throw std::invalid_argument("--dataset: " + program + " learns from actors; offline training is es-train's");
    if (!config.dataset.empty() && !std::filesystem::is_regular_file(config.dataset))
      throw std::invalid_argument("--dataset " + config.dataset + ": no such file");
    if (!config.save_replay.empty() && (program != "es-train" || !config.dataset.empty()))
      throw std::invalid_argument("--save-replay: only es-train's online runs hold a replay of their own steps");
    if (!config.save_replay.empty() && std::filesystem::exists(config.save_replay))
      throw std::invalid_argument("--save-replay " + config.save_replay + " exists; a dataset is never overwritten");
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    print_error(program, e.what());
    return 2;
  }
  return std::nullopt;
}

void write_config(const RunDir& run, CLI::App& app) {
  // The file records what the run resolved, not the sentinels it was given ("critics=0": the algorithm's): each
  // valued option's default is read back from its finalized variable, and a given value yields to it. Flags keep
  // what was given (a negated flag's variable reads the other way round).
  for (CLI::Option* option : app.get_options()) {
    if (option == app.get_config_ptr() || !option->get_configurable() || option->get_expected_min() == 0) continue;
    option->default_str("");
    option->capture_default_str();
    if (!option->get_default_str().empty()) option->clear();
  }
  // Put in place whole: the other processes of a distributed run read it (--resume) while es-learner writes it,
  // and a half-written one would give them the defaults.
  write_file_whole(run.file("config.toml"), [&](std::ostream& out) {
    out << app.config_to_str(/*default_also=*/true, /*write_description=*/false);
  });
}

const std::atomic<bool>& stop_on_signals() {
  // A SIGINT or SIGHUP ignored on entry stays ignored, as for any Unix tool: a script's shell ignores SIGINT in the
  // jobs it starts in the background (es-launch's processes), so that Ctrl-C reaches the script, which stops them
  // in order; nohup ignores SIGHUP. Otherwise a closed terminal stops the process as cleanly as SIGTERM.
  for (const int sig : {SIGINT, SIGHUP}) {
    struct sigaction on_entry {};
    sigaction(sig, nullptr, &on_entry);
    if (on_entry.sa_handler != SIG_IGN) signal(sig, on_signal);
  }
  signal(SIGTERM, on_signal);
  return g_stop;
}

}  // namespace es
