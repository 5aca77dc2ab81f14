#pragma once
// The command line every es-rl training process shares (es-train, es-learner, es-actor): the training flags with
// the --resume DIR convenience (DIR/config.toml is read first; flags given now still win), errors reported as
// one line "<program>: error: ...", the run's config.toml, and stopping on a signal. es-launch passes every
// process the same training flags, so each process reads them the same way.

#include <atomic>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "common/env/env.h"
#include "common/run_dir.h"
#include "learner/train_config.h"

namespace es {

// Parses argv into app, which holds add_train_flags(app, config) and the process's own flags, finalizes config
// and makes its env once, so a bad --env or model file fails before anything touches the disk. Returns nullopt
// to go on, or the exit code to return at once (0 after --help, 2 after a one-line error).
std::optional<int> parse_command_line(CLI::App& app, TrainConfig& config, int argc, char** argv,
                                      const std::string& program);

// Flag checks that say "must be > 0" / "must be >= 0" (CLI11's own print their range up to the type's maximum)
// and refuse NaN.
CLI::Validator positive();
CLI::Validator non_negative();


// Writes the resolved configuration (every configurable flag, defaults included, each algorithm-dependent one at
// the value the run uses) to <run>/config.toml.
void write_config(const RunDir& run, CLI::App& app);

// Turns SIGTERM, and SIGINT and SIGHUP unless ignored on entry, into a flag the process's loop polls; call once,
// after setup that may not be cut short.
const std::atomic<bool>& stop_on_signals();

}  // namespace es
