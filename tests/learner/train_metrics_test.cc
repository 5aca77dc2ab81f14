// train.csv's window: each column's mean over the updates that report it, and a saved window read back, including
// one saved before the disagreement count existed.

#include "learner/train_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace es {
namespace {

std::vector<std::string> last_row(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line)) last = line;
  std::vector<std::string> cells;
  std::stringstream ls(last);
  for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
  return cells;
}

class TrainMetricsTest : public ::testing::Test {
 protected:
  std::string dir = (std::filesystem::temp_directory_path() / ("es_metrics_" + std::to_string(::getpid()))).string();
  void SetUp() override { std::filesystem::create_directories(dir); }
  void TearDown() override { std::filesystem::remove_all(dir); }
};

// REDQ measures the ensemble's disagreement on its actor updates only; the others report NaN, which must not
// reach the mean, as skipped actor updates do not reach actor_loss.
TEST_F(TrainMetricsTest, MeansCountOnlyTheUpdatesThatReportAValue) {
  TrainMetrics m(dir + "/train.csv", dir + "/eval.csv", std::nullopt, 0.0, {});
  const float nan = std::nanf("");
  m.add_update({.critic_loss = 1, .actor_loss = nan, .q_mean = 2, .ensemble_std = nan}, 1e-3, 1, 1, 4);
  m.add_update({.critic_loss = 3, .actor_loss = -5, .q_mean = 2, .ensemble_std = 0.5f}, 1e-3, 2, 2, 4);
  m.add_update({.critic_loss = 1, .actor_loss = nan, .q_mean = 2, .ensemble_std = nan}, 1e-3, 3, 3, 4);
  m.add_update({.critic_loss = 3, .actor_loss = -7, .q_mean = 2, .ensemble_std = 1.5f}, 1e-3, 4, 4, 4);
  auto row = last_row(dir + "/train.csv");  // env_steps,updates,wall_s,critic_loss,actor_loss,q_mean,ensemble_std,…
  EXPECT_EQ(row[3], "2");
  EXPECT_EQ(row[4], "-6");
  EXPECT_EQ(row[6], "1");
  for (int u = 5; u <= 8; ++u)
    m.add_update({.critic_loss = 1, .actor_loss = nan, .q_mean = 2, .ensemble_std = nan}, 1e-3, u, u, 4);
  row = last_row(dir + "/train.csv");
  EXPECT_EQ(row[4], "nan");
  EXPECT_EQ(row[6], "nan") << "no update of the window measured it";
}

TrainWindow read_window(std::stringstream& bytes, bool counts_disagreement) {
  TrainWindow w;
  BinaryReader r(bytes, "window");
  w.load(r, counts_disagreement);
  return w;
}

TEST_F(TrainMetricsTest, WindowRoundTripsAndReadsTheFormatBeforeTheDisagreementCount) {
  const TrainWindow w{.updates = 7, .actor_updates = 3, .disagreement_updates = 3, .start_env_steps = 40,
                      .critic_loss = 1.5, .actor_loss = -2, .q_mean = 9, .ensemble_std = 0.75, .update_s = 0.01};
  std::stringstream saved;
  BinaryWriter out(saved);
  w.save(out);
  const TrainWindow back = read_window(saved, /*counts_disagreement=*/true);
  EXPECT_EQ(back.updates, 7);
  EXPECT_EQ(back.disagreement_updates, 3);
  EXPECT_EQ(back.start_env_steps, 40);
  EXPECT_EQ(back.ensemble_std, 0.75);
  EXPECT_EQ(back.update_s, 0.01);

  // Checkpoint versions before 3: updates, actor updates, start, then the five sums; every update measured.
  std::stringstream old;
  BinaryWriter o(old);
  for (const int64_t v : {7, 3, 40}) o.pod<int64_t>(v);
  for (const double v : {1.5, -2.0, 9.0, 0.75, 0.01}) o.pod<double>(v);
  const TrainWindow from_old = read_window(old, /*counts_disagreement=*/false);
  EXPECT_EQ(from_old.disagreement_updates, 7);
  EXPECT_EQ(from_old.start_env_steps, 40);
  EXPECT_EQ(from_old.update_s, 0.01);
}

}  // namespace
}  // namespace es
