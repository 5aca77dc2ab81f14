// A diverged update is caught by its figures or by the acting weights, whichever shows it first, and the
// ordinary NaN markers (no actor step, no disagreement measured) are not taken for divergence.

#include "learner/divergence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/rng.h"
#include "learner/td3.h"
#include "learner/train_metrics.h"
#include "tests/learner/bandit.h"

namespace es {
namespace {

using testing::contextual_bandit;
using testing::unit_box;

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

std::string diverged_message(const UpdateStats& s) {
  try {
    check_update_finite(s, 41);
  } catch (const TrainingDiverged& e) {
    return e.what();
  }
  return "";
}

TEST(CheckUpdateFinite, PassesFiniteFiguresAndTheMarkersOfSkippedParts) {
  EXPECT_NO_THROW(check_update_finite({.critic_loss = 1, .actor_loss = -2, .q_mean = 3, .ensemble_std = 0.1f}, 1));
  EXPECT_NO_THROW(check_update_finite({.critic_loss = 1, .actor_loss = kNan, .q_mean = 3, .ensemble_std = kNan}, 1));
}

TEST(CheckUpdateFinite, NamesTheFirstFigureThatIsNotFiniteAndTheUpdate) {
  const struct {
    UpdateStats stats;
    const char* says;
  } cases[] = {
      {{.critic_loss = kNan, .actor_loss = -2, .q_mean = 3, .ensemble_std = 0.1f}, "critic_loss is nan"},
      {{.critic_loss = kInf, .actor_loss = -2, .q_mean = kNan, .ensemble_std = 0.1f}, "critic_loss is inf"},
      {{.critic_loss = 1, .actor_loss = kNan, .q_mean = -kInf, .ensemble_std = 0.1f}, "q_mean is -inf"},
      {{.critic_loss = 1, .actor_loss = -kInf, .q_mean = 3, .ensemble_std = 0.1f}, "actor_loss is -inf"},
      {{.critic_loss = 1, .actor_loss = kNan, .q_mean = 3, .ensemble_std = kInf}, "ensemble_std is inf"},
  };
  for (const auto& c : cases) {
    const std::string what = diverged_message(c.stats);
    EXPECT_NE(what.find(std::string("training diverged at update 41: ") + c.says), std::string::npos) << what;
    EXPECT_NE(what.find("checkpoints/latest.ckpt"), std::string::npos) << what;
  }
}

Td3Config reckless_config() {
  Td3Config c;
  c.hidden = {16, 16};
  c.actor_lr = 1e4f;  // far past any sane step: the weights overflow in a few updates
  c.critic_lr = 1e4f;
  return c;
}

TEST(FinitePolicyParams, GivesTheActingWeightsWhileFiniteAndNamesTheFirstThatIsNot) {
  Rng data_rng(7);
  Td3 agent(2, unit_box(1), reckless_config(), 3);
  const auto finite = finite_policy_params(agent);
  EXPECT_EQ(finite.data(), agent.policy_params().data());
  EXPECT_EQ(finite.size(), agent.policy_params().size());

  const TransitionBatch batch = contextual_bandit(data_rng, 64);
  for (int u = 0; u < 50 && std::isfinite((agent.policy_params().array() * 0.0f).sum()); ++u) agent.update(batch);
  const auto p = agent.policy_params();
  Eigen::Index first = 0;
  while (first < p.size() && std::isfinite(p[first])) ++first;
  ASSERT_LT(first, p.size()) << "the reckless learning rates did not diverge in 50 updates";
  try {
    finite_policy_params(agent);
    FAIL() << "non-finite weights passed";
  } catch (const TrainingDiverged& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("at update " + std::to_string(agent.updates()) + ": acting weight " + std::to_string(first) +
                        " of " + std::to_string(p.size()) + " is "),
              std::string::npos)
        << what;
  }
}

// Every mode trains through timed_update: the diverged update throws before its figures reach train.csv.
TEST(TimedUpdate, StopsAtTheFirstDivergedUpdateBeforeItsRow) {
  const auto dir = std::filesystem::temp_directory_path() / ("es_divergence_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  TrainMetrics metrics((dir / "train.csv").string(), (dir / "eval.csv").string(), std::nullopt, 0.0, {});
  Rng data_rng(8);
  Td3 agent(2, unit_box(1), reckless_config(), 4);
  const TransitionBatch batch = contextual_bandit(data_rng, 64);
  int64_t thrown_at = -1;
  for (int u = 0; u < 50 && thrown_at < 0; ++u) {
    try {
      metrics.timed_update(agent, batch, u, /*log_every=*/1);
    } catch (const TrainingDiverged&) {
      thrown_at = agent.updates();
    }
  }
  ASSERT_GT(thrown_at, 0) << "50 updates at reckless learning rates, none caught";
  EXPECT_EQ(metrics.window().updates, 0) << "the diverged update reached the open window";
  std::ifstream csv(dir / "train.csv");
  std::string line;
  int64_t rows = -1;  // the header
  while (std::getline(csv, line)) {
    if (++rows == 0) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    ASSERT_GT(cells.size(), 5u) << line;
    EXPECT_TRUE(std::isfinite(std::stod(cells[3])) && std::isfinite(std::stod(cells[5])))  // critic_loss, q_mean
        << line;
  }
  EXPECT_EQ(rows, thrown_at - 1) << "one row per update before the diverged one";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace es
