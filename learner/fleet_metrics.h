#pragma once
// fleet.csv of a distributed run: one row every few seconds with what each stage moved and how long it waited,
// so a user sees which one is the bottleneck. Each row covers the interval since the previous one:
//   wall_s, env_steps, updates              where the run is (env_steps: transitions the fleet had stored)
//   actors_connected                        actors heard from in the last 10 s
//   replay_size                             transitions the replay holds
//   transitions_in_per_s, samples_out_per_s transitions stored / sampled per second, over the interval
//   updates_per_s                           learner updates per second
//   weight_lag_mean, weight_lag_max         published version minus the version each acting actor used: how
//                                           far delivery lags (versions are update counts, so the lag is in
//                                           updates; NaN while no actor acts with learned weights)
//   policy_age_mean, policy_age_max         updates the learner made since the weights each acting actor uses
//                                           (version v holds them after v - 1 updates): how old the acting
//                                           policy is, publish interval included (NaN likewise)
//                                           Both are sampled at every observe() (es-learner: every update), so
//                                           a row holds their mean over its interval and their maximum in it.
//   learner_wait_s                          seconds the learner waited for samples
//   actor_ack_wait_s                        seconds an actor was blocked on its window (mean over actors)
//   insert_wait_s, sample_wait_s            seconds the replay's rate limiter held inserts / sample requests
//   limiter_wait_s                          their sum
//   lost_batches, refused_messages          the replay's totals so far
//   episodes, episode_return_mean           training episodes the actors finished in the interval
// Not thread-safe.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/csv.h"
#include "es.pb.h"

namespace es {

// The learner's side of one row.
struct LearnerProgress {
  double wall_s = 0;
  int64_t env_steps = 0;
  int64_t updates = 0;
  uint64_t published_version = 0;
  double learner_wait_s = 0;  // total so far
};

class FleetMetrics {
 public:
  // A fresh file, or with resumed_at (the checkpoint's fleet env step) the existing one continued from there.
  FleetMetrics(const std::string& path, std::optional<int64_t> resumed_at);
  // Rows a resume dropped: what a learner that died after its checkpoint had written.
  int64_t dropped_rows() const { return csv_.dropped_rows(); }

  void add_episodes(const std::vector<wire::EpisodeStat>& episodes);
  // Samples the weight lag and policy age of the actors the replay reports, for the current row.
  void observe(uint64_t published_version, int64_t updates, const wire::ReplayStats& replay);
  // Writes the row for the interval since the previous call (the first call only sets the baseline), observing
  // once more first; replay is null before the replay has reported.
  void row(const LearnerProgress& learner, const wire::ReplayStats* replay);

  static constexpr double kConnectedWithin_s = 10;

 private:
  CsvWriter csv_;
  bool first_ = true;
  LearnerProgress last_;
  wire::ReplayStats last_replay_;
  std::map<std::string, double> last_ack_wait_s_;  // by actor peer id
  int64_t episodes_ = 0;
  double return_sum_ = 0;
  // observe()'s samples since the last row: those with an actor acting with learned weights.
  struct Staleness {
    int64_t samples = 0;
    double lag_sum = 0, lag_max = 0, age_sum = 0, age_max = 0;
  } staleness_;
};

}  // namespace es
