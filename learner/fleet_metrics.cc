#include "learner/fleet_metrics.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace es {
namespace {

// Counters restart with a restarted process; an increase is then counted from zero.
double increase(double now, double before) { return now >= before ? now - before : now; }

}  // namespace

FleetMetrics::FleetMetrics(const std::string& path, std::optional<int64_t> resumed_at)
    : csv_(path,
           {"wall_s", "env_steps", "updates", "actors_connected", "replay_size", "transitions_in_per_s",
            "samples_out_per_s", "updates_per_s", "weight_lag_mean", "weight_lag_max", "policy_age_mean",
            "policy_age_max", "learner_wait_s", "actor_ack_wait_s", "insert_wait_s", "sample_wait_s",
            "limiter_wait_s", "lost_batches", "refused_messages", "episodes", "episode_return_mean"},
           resume_at_env_step(resumed_at)) {}

void FleetMetrics::add_episodes(const std::vector<wire::EpisodeStat>& episodes) {
  for (const wire::EpisodeStat& e : episodes) {
    ++episodes_;
    return_sum_ += e.episode_return();
  }
}

void FleetMetrics::observe(uint64_t published_version, int64_t updates, const wire::ReplayStats& replay) {
  // A version past the count it is compared with (a learner restarted behind its actors' weights) counts as 0.
  const auto behind = [](uint64_t count, uint64_t version) {
    return count > version ? static_cast<double>(count - version) : 0.0;
  };
  int acting = 0;
  double lag_sum = 0, age_sum = 0;
  for (const wire::ActorStats& a : replay.actors()) {
    if (a.last_seen_s() > kConnectedWithin_s || a.policy_version() == 0) continue;  // gone, or acting randomly
    ++acting;
    const double lag = behind(published_version, a.policy_version());
    // Version v holds the weights after v - 1 updates, so the age counts the updates since.
    const double age = behind(static_cast<uint64_t>(updates) + 1, a.policy_version());
    lag_sum += lag;
    age_sum += age;
    staleness_.lag_max = std::max(staleness_.lag_max, lag);
    staleness_.age_max = std::max(staleness_.age_max, age);
  }
  if (acting == 0) return;
  ++staleness_.samples;
  staleness_.lag_sum += lag_sum / acting;
  staleness_.age_sum += age_sum / acting;
}

void FleetMetrics::row(const LearnerProgress& learner, const wire::ReplayStats* replay) {
  const wire::ReplayStats r = replay ? *replay : wire::ReplayStats{};
  const double dt = learner.wall_s - last_.wall_s;
  const auto per_s = [&](double delta) { return dt > 0 ? delta / dt : 0.0; };

  int connected = 0;
  double ack_wait_sum = 0;
  for (const wire::ActorStats& a : r.actors()) {
    if (a.last_seen_s() > kConnectedWithin_s) continue;
    ++connected;
    const auto known = last_ack_wait_s_.find(a.peer_id());
    ack_wait_sum += increase(a.ack_wait_s(), known == last_ack_wait_s_.end() ? 0.0 : known->second);
    last_ack_wait_s_[a.peer_id()] = a.ack_wait_s();
  }
  observe(learner.published_version, learner.updates, r);
  const Staleness st = std::exchange(staleness_, {});
  if (first_) {  // the baseline the first interval is measured from
    first_ = false;
    last_ = learner;
    last_replay_ = r;
    return;
  }
  const double insert_wait = increase(r.insert_wait_s(), last_replay_.insert_wait_s());
  const double sample_wait = increase(r.sample_wait_s(), last_replay_.sample_wait_s());
  const double nan = std::nan("");
  const auto samples = static_cast<double>(st.samples);
  csv_.row({learner.wall_s, static_cast<double>(learner.env_steps), static_cast<double>(learner.updates),
            static_cast<double>(connected), static_cast<double>(r.size()),
            per_s(increase(static_cast<double>(r.inserted()), static_cast<double>(last_replay_.inserted()))),
            per_s(increase(static_cast<double>(r.sampled()), static_cast<double>(last_replay_.sampled()))),
            per_s(static_cast<double>(learner.updates - last_.updates)), st.samples ? st.lag_sum / samples : nan,
            st.samples ? st.lag_max : nan, st.samples ? st.age_sum / samples : nan, st.samples ? st.age_max : nan,
            increase(learner.learner_wait_s, last_.learner_wait_s),
            connected ? ack_wait_sum / connected : 0.0, insert_wait, sample_wait, insert_wait + sample_wait,
            static_cast<double>(r.lost_batches()), static_cast<double>(r.refused_messages()),
            static_cast<double>(episodes_), episodes_ ? return_sum_ / static_cast<double>(episodes_) : nan});
  last_ = learner;
  last_replay_ = r;
  episodes_ = 0;
  return_sum_ = 0;
}

}  // namespace es
