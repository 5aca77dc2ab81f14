// es-learner: the learner of a distributed run. The same agent as es-train, sampling from es-replay and
// publishing its acting weights to the es-actors; es-launch starts it together with the replay and the actors.

#include "common/error_line.h"
#include "learner/command_line.h"
#include "learner/distributed_learner.h"
#include "learner/divergence.h"

namespace {

void add_fleet_flags(CLI::App& app, es::FleetConfig& f) {
  // Endpoints differ per launch, so they stay out of config.toml: a resumed run is given them again.
  app.add_option("--replay", f.replay, "es-replay's learner endpoint")->capture_default_str()->configurable(false);
  app.add_option("--weights-bind", f.weights_bind, "Where to publish weights for the actors")
      ->capture_default_str()->configurable(false);
  app.add_option("--publish-every", f.publish_every, "Updates between weight publishes")->capture_default_str()
      ->check(es::positive());
  app.add_option("--prefetch", f.prefetch, "Sample requests in flight")->capture_default_str()
      ->check(CLI::Range(1, 64));
  app.add_option("--batches-per-request", f.batches_per_request,
                 "Batches sampled per request (fewer, larger replies; at most the replay's largest sample)")
      ->capture_default_str()->check(CLI::Range(1, 64));
  app.add_option("--replay-timeout", f.replay_timeout_s, "Seconds without a reply before the replay is presumed gone")
      ->capture_default_str()->check(es::positive());
  app.add_option("--fleet-every", f.fleet_every_s, "Seconds between fleet.csv rows")->capture_default_str()
      ->check(es::positive());
}

}  // namespace

int main(int argc, char** argv) {
  es::TrainConfig config;
  es::FleetConfig fleet;
  CLI::App app{"es-learner: the learner of a distributed es-rl run (see es-launch)"};
  es::add_train_flags(app, config);
  add_fleet_flags(app, fleet);
  if (const auto exit_code = es::parse_command_line(app, config, argc, argv, "es-learner")) return *exit_code;
  std::shared_ptr<spdlog::logger> log;
  try {
    es::RunDir run(config.run_dir, !config.resume.empty());
    log = es::make_run_logger(run, "es-learner");
    es::DistributedLearner learner(config, fleet, run, log);
    es::write_config(run, app);  // once the run is accepted: a refused --resume leaves it as it was
    const std::atomic<bool>& stop = es::stop_on_signals();
    learner.run(stop);
    return stop.load() ? 130 : 0;
  } catch (const std::exception& e) {
    es::print_error("es-learner", e.what());
    if (log) es::log_run_error(*log, e.what());
    return es::failure_exit_status(e);
  }
}
