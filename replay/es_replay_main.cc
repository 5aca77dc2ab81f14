// es-replay: the replay process. Takes transitions from es-actor processes and serves sampled batches to
// es-learner at the ratio its rate limiter keeps; docs/protocol.md is the contract. It takes every shared training
// flag, so es-launch can give each process the same command line.

#include <algorithm>
#include <filesystem>

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "common/error_line.h"
#include "common/run_dir.h"
#include "learner/command_line.h"
#include "replay/replay_server.h"

namespace {

// The replay's own flags; 0 means "derive from the shared training flags" (see resolve()).
struct ReplayFlags {
  std::string actor_bind = "tcp://*:5555";
  std::string learner_bind = "tcp://*:5556";
  int64_t capacity = 0;
  int64_t min_size = 0;
  double samples_per_insert = 0;
  double spi_tolerance = 0;
  std::string snapshot_path;
  double snapshot_every_s = 300;
  bool restore = false;
  bool journal = true;
};

// How far, in env steps, the learner may run ahead of or behind the exact ratio by default: about one Hopper
// episode, 0.1% of a 1M-step run, and room for several actors' windows of batches in flight, so neither side
// stalls on a round trip while the ratio still holds closely.
constexpr double kDefaultToleranceSteps = 1000;

void add_replay_flags(CLI::App& app, ReplayFlags& f) {
  app.add_option("--actor-bind", f.actor_bind, "ZeroMQ endpoint the actors' socket binds")->capture_default_str();
  app.add_option("--learner-bind", f.learner_bind, "ZeroMQ endpoint the learners' socket binds")->capture_default_str();
  app.add_option("--capacity", f.capacity, "Transitions the replay holds (default: --buffer-size)");
  app.add_option("--min-size", f.min_size,
                 "Transitions stored before sampling starts (default: --start-steps if > 0, else --batch-size)");
  app.add_option("--samples-per-insert", f.samples_per_insert,
                 "Transitions sampled per transition inserted (default: --batch-size, one update per env step)");
  app.add_option("--spi-tolerance", f.spi_tolerance,
                 "Rate limiter error buffer, in sampled transitions (default: 1000 x --samples-per-insert, at least "
                 "--batch-size)");
  app.add_option("--snapshot-path", f.snapshot_path, "Snapshot file (default: <run-dir>/replay.snap with --run-dir)");
  app.add_option("--snapshot-every-s", f.snapshot_every_s, "Seconds between snapshots (0: only the final one)")
      ->capture_default_str();
  app.add_flag("--restore", f.restore, "Start from the snapshot and the journal after it (either must exist)");
  app.add_flag("--journal,!--no-journal", f.journal,
               "Append every stored batch to <snapshot>.journal.<n> before acknowledging it, so that a replay that "
               "dies loses nothing acknowledged since its last snapshot")
      ->capture_default_str();
}

// Fills the defaults that derive from the training flags and checks them; throws std::invalid_argument. The
// server checks the rest of its config itself.
es::ReplayServerConfig resolve(const ReplayFlags& f, const es::TrainConfig& train, const std::string& run_dir,
                               const es::env::EnvSpec& spec) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
  };
  es::ReplayServerConfig c;
  c.actor_bind = f.actor_bind;
  c.learner_bind = f.learner_bind;
  c.algo = train.algo;
  c.seed = train.seed;
  c.shape.env_id = spec.id;
  c.shape.obs_dim = spec.obs_dim;
  c.shape.act_dim = spec.act_dim;
  c.shape.env_digest = spec.digest;
  require(f.capacity >= 0, "--capacity must be positive");
  c.shape.capacity = f.capacity > 0 ? f.capacity : train.buffer_size;
  require(f.min_size >= 0, "--min-size must be positive");
  es::RateLimiterConfig& l = c.shape.limiter;
  l.min_size_to_sample = f.min_size > 0
                             ? f.min_size
                             : (train.exploration.start_steps > 0 ? train.exploration.start_steps : train.batch_size);
  require(l.min_size_to_sample <= c.shape.capacity, "--min-size " + std::to_string(l.min_size_to_sample) +
                                                        " exceeds --capacity " + std::to_string(c.shape.capacity) +
                                                        ": sampling could never start");
  require(f.samples_per_insert >= 0, "--samples-per-insert must be positive");
  l.samples_per_insert =
      f.samples_per_insert > 0 ? f.samples_per_insert : static_cast<double>(train.batch_size) * train.updates_per_step;
  require(f.spi_tolerance >= 0, "--spi-tolerance must be positive");
  l.error_buffer = f.spi_tolerance > 0
                       ? f.spi_tolerance
                       : std::max(kDefaultToleranceSteps * l.samples_per_insert, static_cast<double>(train.batch_size));
  // A batch is sampled only while it fits the limiter's window of 2 x error buffer.
  require(2 * l.error_buffer >= train.batch_size,
          "--spi-tolerance " + std::to_string(l.error_buffer) + " is under half of --batch-size " +
              std::to_string(train.batch_size) + ": no batch could ever be sampled");
  c.snapshot_path = !f.snapshot_path.empty() ? f.snapshot_path
                    : !run_dir.empty()       ? (std::filesystem::path(run_dir) / "replay.snap").string()
                                             : std::string();
  c.snapshot_every_s = f.snapshot_every_s;
  c.restore = f.restore;
  c.journal = f.journal;
  c.accept_env_change = train.accept_env_change;
  return c;
}

// Info and up to the terminal; everything to <run-dir>/logs/replay.log when there is a run directory.
std::shared_ptr<spdlog::logger> make_logger(const std::string& run_dir) {
  auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  console->set_level(spdlog::level::info);
  std::vector<spdlog::sink_ptr> sinks{console};
  if (!run_dir.empty()) {
    const auto dir = std::filesystem::path(run_dir) / "logs";
    std::filesystem::create_directories(dir);
    sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>((dir / "replay.log").string()));
  }
  auto log = std::make_shared<spdlog::logger>("es-replay", sinks.begin(), sinks.end());
  log->set_level(spdlog::level::debug);
  log->flush_on(spdlog::level::info);
  return log;
}

}  // namespace

int main(int argc, char** argv) {
  es::TrainConfig train;
  ReplayFlags flags;
  CLI::App app{"es-replay: the replay buffer process (actors insert, learners sample, at a fixed ratio)"};
  es::add_train_flags(app, train);
  add_replay_flags(app, flags);
  if (const auto exit_code = es::parse_command_line(app, train, argc, argv, "es-replay")) return *exit_code;
  es::ReplayServerConfig config;
  // finalize() invents a run directory when none is given; the replay writes into one only when told to.
  const std::string run_dir = app.count("--run-dir") > 0 || !train.resume.empty() ? train.run_dir : std::string();
  try {
    config = resolve(flags, train, run_dir, es::env::make_env(train.env, es::env_options(train))->spec());
  } catch (const std::exception& e) {
    es::print_error("es-replay", e.what());
    return 2;
  }
  try {
    // Two replays on one snapshot would write it in turns, each over the other's (a second es-launch --resume of
    // a running run would start one): the second is refused before it reads or writes anything.
    std::shared_ptr<const int> snapshot_lock;
    if (!config.snapshot_path.empty())
      snapshot_lock = es::lock_for_this_process(config.snapshot_path + ".lock", "snapshot " + config.snapshot_path);
    auto log = make_logger(run_dir);
    es::ReplayServer server(config, log);
    server.run(es::stop_on_signals());
    log->info("stopping");
    server.snapshot();
    return 0;
  } catch (const std::exception& e) {
    es::print_error("es-replay", e.what());
    return 1;
  }
}
