// The distributed learner's own parts that need no network: fleet.csv's arithmetic and the evaluation thread.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "learner/async_evaluator.h"
#include "learner/fleet_metrics.h"

namespace es {
namespace {

std::vector<std::map<std::string, std::string>> read_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::map<std::string, std::string> row;
    size_t i = 0;
    for (std::string cell; std::getline(ls, cell, ','); ++i) row[header.at(i)] = cell;
    rows.push_back(row);
  }
  return rows;
}

wire::ActorStats* add_actor(wire::ReplayStats* s, const std::string& id, uint64_t version, double ack_wait,
                            double last_seen = 0.1) {
  wire::ActorStats* a = s->add_actors();
  a->set_peer_id(id);
  a->set_policy_version(version);
  a->set_ack_wait_s(ack_wait);
  a->set_last_seen_s(last_seen);
  return a;
}

TEST(FleetMetrics, RowsCoverTheIntervalSinceThePreviousOne) {
  const auto path = std::filesystem::temp_directory_path() / ("es_fleet_" + std::to_string(::getpid()) + ".csv");
  {
    FleetMetrics fleet(path.string(), /*resumed_at=*/std::nullopt);
    wire::ReplayStats r;
    r.set_inserted(1000);
    r.set_sampled(5000);
    r.set_insert_wait_s(1.0);
    add_actor(&r, "actor-0", 0, 2.0);
    fleet.row({.wall_s = 10, .env_steps = 1000, .updates = 100, .published_version = 101, .learner_wait_s = 3}, &r);
    r.set_inserted(3000);
    r.set_sampled(45000);
    r.set_insert_wait_s(1.5);
    r.set_sample_wait_s(0.25);
    r.clear_actors();
    add_actor(&r, "actor-0", 301, 2.5);
    add_actor(&r, "actor-1", 361, 0.5);             // new: its whole wait falls in this interval
    add_actor(&r, "actor-2", 1, 9.0, /*last_seen=*/60);  // gone: not counted
    wire::EpisodeStat e;
    e.set_episode_return(10);
    fleet.add_episodes({e, e});
    // Samples within the interval: one with both actors on the newest weights (lag 0, age 20 updates), one with
    // the only actor heard from acting randomly (no sample), and the row's own.
    wire::ReplayStats caught_up, random;
    add_actor(&caught_up, "actor-0", 401, 2.5);
    add_actor(&caught_up, "actor-1", 401, 0.5);
    add_actor(&caught_up, "actor-2", 1, 9.0, /*last_seen=*/60);
    add_actor(&random, "actor-0", 0, 2.5);
    fleet.observe(401, 420, caught_up);
    fleet.observe(401, 430, random);
    fleet.row({.wall_s = 12, .env_steps = 3000, .updates = 500, .published_version = 401, .learner_wait_s = 4}, &r);
  }
  const auto rows = read_csv(path);
  ASSERT_EQ(rows.size(), 1u) << "the first call only sets the baseline";
  const auto& row = rows[0];
  const auto num = [&](const char* col) { return std::stod(row.at(col)); };
  EXPECT_EQ(num("actors_connected"), 2);
  EXPECT_EQ(num("transitions_in_per_s"), 1000);
  EXPECT_EQ(num("samples_out_per_s"), 20000);
  EXPECT_EQ(num("updates_per_s"), 200);
  // The row's own sample: lags 401 - 301 and 401 - 361, mean 70; ages (version v: after v - 1 updates) 200 and
  // 140, mean 170. Over the interval's two samples:
  EXPECT_EQ(num("weight_lag_mean"), 35);  // (0 + 70) / 2
  EXPECT_EQ(num("weight_lag_max"), 100);
  EXPECT_EQ(num("policy_age_mean"), 95);  // (20 + 170) / 2
  EXPECT_EQ(num("policy_age_max"), 200);
  EXPECT_EQ(num("learner_wait_s"), 1);
  EXPECT_EQ(num("actor_ack_wait_s"), 0.5);  // (0.5 + 0.5) / 2
  EXPECT_EQ(num("insert_wait_s"), 0.5);
  EXPECT_EQ(num("sample_wait_s"), 0.25);
  EXPECT_EQ(num("limiter_wait_s"), 0.75);
  EXPECT_EQ(num("episodes"), 2);
  EXPECT_EQ(num("episode_return_mean"), 10);
  std::filesystem::remove(path);
}

TEST(AsyncEvaluator, GivesWhatASynchronousEvaluationGivesAndKeepsOnlyTheNewestWaitingRequest) {
  auto env = env::make_env("Hopper-v2");
  const ActionBox box(env->spec().action_low, env->spec().action_high);
  const nn::MlpSpec spec = deterministic_policy_spec(env->spec().obs_dim, env->spec().act_dim, {8});
  std::vector<float> params(static_cast<size_t>(nn::parameter_count(spec)));
  for (size_t i = 0; i < params.size(); ++i) params[i] = 0.05f * std::sin(static_cast<float>(i));
  Policy reference(spec, box);
  reference.set_params(params);
  auto reference_env = env::make_env("Hopper-v2");
  const EvalResult expected = evaluate(*reference_env, reference, 2, 100);

  AsyncEvaluator evaluator(std::move(env), Policy(spec, box), 2, 100);
  for (int i = 0; i < 5; ++i) evaluator.submit(params, 1000 * i, 10 * i);
  const std::vector<EvalDone> done = evaluator.finish();
  ASSERT_FALSE(done.empty()) << "the last request always runs";
  EXPECT_EQ(static_cast<int64_t>(done.size()) + evaluator.skipped(), 5);
  EXPECT_EQ(done.back().env_steps, 4000);
  EXPECT_EQ(done.back().updates, 40);
  for (const EvalDone& d : done) {
    EXPECT_EQ(d.result.return_mean, expected.return_mean);
    EXPECT_EQ(d.result.length_mean, expected.length_mean);
  }
  EXPECT_FALSE(evaluator.poll());
}

TEST(AsyncEvaluator, RethrowsWhatAnEvaluationThrewOnTheLearnersThread) {
  auto env = env::make_env("Hopper-v2");
  const ActionBox box(env->spec().action_low, env->spec().action_high);
  const nn::MlpSpec spec = deterministic_policy_spec(env->spec().obs_dim, env->spec().act_dim, {8});
  std::vector<float> params(static_cast<size_t>(nn::parameter_count(spec)), 0.01f);
  params.back() = std::numeric_limits<float>::quiet_NaN();  // an output bias: the env refuses the action

  AsyncEvaluator evaluator(std::move(env), Policy(spec, box), 2, 100);
  evaluator.submit(params, 1000, 10);
  try {
    evaluator.finish();
    FAIL() << "finish() returned";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("is not finite"), std::string::npos) << e.what();
  }
  EXPECT_THROW(evaluator.poll(), std::invalid_argument) << "the error stays: nothing runs after it";
}

}  // namespace
}  // namespace es
