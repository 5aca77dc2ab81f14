#include <gtest/gtest.h>

#include <sys/resource.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "common/dataset/d4rl_file.h"
#include "common/dataset/qlearning.h"
#include "common/dataset/reference_scores.h"

namespace es::dataset {
namespace {

namespace fs = std::filesystem;

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = (fs::temp_directory_path() / ("es_dataset_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name()))
              .string();
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }

  // Runs the h5py side of the format (tests/dataset/h5py_d4rl.py); returns its stdout.
  std::string h5py(const std::string& command, const std::string& path) {
    const std::string out = dir + "/h5py.out";
    const std::string line =
        std::string("/usr/bin/python3 ") + ES_H5PY_SCRIPT + " " + command + " " + path + " > " + out;
    EXPECT_EQ(std::system(line.c_str()), 0) << line;
    std::ifstream in(out);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  std::string dir;
};

// Rows as a small episode set would have them: obs 2, act 1.
D4rlData sample(int n) {
  D4rlData d;
  d.observations.resize(2, n);
  d.actions.resize(1, n);
  d.rewards.resize(1, n);
  d.next_observations.resize(2, n);
  for (int j = 0; j < n; ++j) {
    d.observations.col(j) << static_cast<float>(j), static_cast<float>(-j) * 0.5f;
    d.next_observations.col(j) = d.observations.col(j) * 3.0f;
    d.actions(0, j) = 0.1f * static_cast<float>(j) - 0.3f;
    d.rewards(j) = static_cast<float>(j) + 0.25f;
  }
  d.terminals.assign(static_cast<size_t>(n), 0);
  d.timeouts.assign(static_cast<size_t>(n), 0);
  return d;
}

void expect_same(const D4rlData& a, const D4rlData& b) {
  EXPECT_EQ(a.observations, b.observations);
  EXPECT_EQ(a.actions, b.actions);
  EXPECT_EQ(a.rewards, b.rewards);
  EXPECT_EQ(a.next_observations, b.next_observations);
  EXPECT_EQ(a.terminals, b.terminals);
  EXPECT_EQ(a.timeouts, b.timeouts);
  EXPECT_EQ(a.env_id, b.env_id);
}

TEST_F(DatasetTest, RoundTripsEveryKey) {
  D4rlData d = sample(5);
  d.terminals[2] = 1;
  d.timeouts[4] = 1;
  d.env_id = "Hopper-v2";
  write_d4rl(dir + "/d.hdf5", d);
  expect_same(read_d4rl(dir + "/d.hdf5", 2, 1), d);
  EXPECT_FALSE(fs::exists(dir + "/d.hdf5.tmp"));
  d.env_id.clear();  // D4RL's own files have no metadata/env_id
  write_d4rl(dir + "/e.hdf5", d);
  EXPECT_EQ(read_d4rl(dir + "/e.hdf5").env_id, "");
}

// A write that fails part way (a file size limit, as on a full disk) says so, naming the file, and leaves the
// dataset that was there whole.
TEST_F(DatasetTest, AFailedWriteLeavesThePreviousDatasetWholeAndSaysWhy) {
  const std::string path = dir + "/kept.hdf5";
  const D4rlData before = sample(5);
  write_d4rl(path, before);
  rlimit limit{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &limit), 0);
  const rlimit small{.rlim_cur = 64 << 10, .rlim_max = limit.rlim_max};
  const auto on_xfsz = std::signal(SIGXFSZ, SIG_IGN);  // else the kernel kills the writer
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string error;
  try {
    write_d4rl(path, sample(20000));  // about 400 KB
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &limit);
  std::signal(SIGXFSZ, on_xfsz);
  EXPECT_NE(error.find("dataset " + path + ": "), std::string::npos) << "error: '" << error << "'";
  EXPECT_FALSE(fs::exists(path + ".tmp")) << "the part-written file stays, holding the space a full disk lacks";
  expect_same(read_d4rl(path, 2, 1), before);
}

TEST_F(DatasetTest, ReadsTheFilesH5pyWritesAsD4rlDoes) {
  // float64 arrays, numpy bools, rewards stored (N, 1), extra groups: a medium-replay file.
  h5py("write-medium-replay", dir + "/mr.hdf5");
  const D4rlData d = read_d4rl(dir + "/mr.hdf5", 3, 2);
  ASSERT_EQ(d.rows(), 7);
  EXPECT_FLOAT_EQ(d.observations(2, 5), 0.5f * 5 + 0.25f * 2);
  EXPECT_FLOAT_EQ(d.actions(1, 3), std::tanh(0.03f - 0.1f));
  EXPECT_FLOAT_EQ(d.rewards(6), 0.1f * 6 - 1.0f);
  EXPECT_FLOAT_EQ(d.next_observations(0, 1), 0.5f + 100.0f);
  EXPECT_EQ(d.terminals, (std::vector<uint8_t>{0, 0, 1, 0, 0, 0, 0}));
  EXPECT_EQ(d.timeouts, (std::vector<uint8_t>{0, 0, 0, 0, 1, 0, 0}));
  EXPECT_EQ(d.env_id, "Walker2d-v2");  // a variable-length string, as h5py stores a str
  // float32, integer terminals, and neither timeouts nor next_observations.
  h5py("write-no-timeouts", dir + "/nt.hdf5");
  const D4rlData e = read_d4rl(dir + "/nt.hdf5");
  EXPECT_EQ(e.rows(), 6);
  EXPECT_EQ(e.obs_dim(), 3);
  EXPECT_EQ(e.terminals, (std::vector<uint8_t>{0, 1, 0, 0, 0, 0}));
  EXPECT_TRUE(e.timeouts.empty());
  EXPECT_EQ(e.next_observations.size(), 0);
}

TEST_F(DatasetTest, H5pyReadsWhatItWritesAsD4rlStoresIt) {
  D4rlData d = sample(4);
  d.terminals[1] = 1;
  d.timeouts[3] = 1;
  d.env_id = "Hopper-v2";
  write_d4rl(dir + "/d.hdf5", d);
  const std::string described = h5py("describe", dir + "/d.hdf5");
  for (const char* line : {"actions float32 (4, 1)", "next_observations float32 (4, 2)", "observations float32 (4, 2)",
                           "rewards float32 (4,)", "terminals bool (4,)", "timeouts bool (4,)",
                           "observations[1] 1 -0.5", "terminals False True False False",
                           "timeouts False False False True", "env_id Hopper-v2"})
    EXPECT_NE(described.find(line), std::string::npos) << "h5py did not see '" << line << "' in:\n" << described;
}

// The message of the refusal read_d4rl throws, or "" if it reads the file.
std::string refusal(const std::string& path, int obs_dim = 0, int act_dim = 0) {
  try {
    read_d4rl(path, obs_dim, act_dim);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST_F(DatasetTest, RefusesABadFileNamingTheFileTheKeyAndTheRow) {
  EXPECT_NE(refusal(dir + "/missing.hdf5").find("missing.hdf5: does not exist"), std::string::npos);
  std::ofstream(dir + "/text.hdf5") << "observations,actions\n1,2\n";
  EXPECT_NE(refusal(dir + "/text.hdf5").find("is not an HDF5 file"), std::string::npos);

  write_d4rl(dir + "/ok.hdf5", sample(3));
  EXPECT_NE(refusal(dir + "/ok.hdf5", 11, 1).find("key 'observations' has 2 columns, the env needs 11"),
            std::string::npos);
  EXPECT_NE(refusal(dir + "/ok.hdf5", 2, 3).find("key 'actions' has 1 columns, the env needs 3"), std::string::npos);

  h5py("write-bad-rows", dir + "/rows.hdf5");
  EXPECT_NE(refusal(dir + "/rows.hdf5").find("key 'actions' has 4 rows, 'observations' has 5"), std::string::npos);

  D4rlData nan = sample(3);
  nan.rewards(1) = std::numeric_limits<float>::quiet_NaN();
  write_d4rl(dir + "/nan.hdf5", nan);
  EXPECT_NE(refusal(dir + "/nan.hdf5").find("key 'rewards' row 1 holds a non-finite value"), std::string::npos);

  D4rlData flag = sample(3);
  flag.terminals[2] = 2;
  write_d4rl(dir + "/flag.hdf5", flag);
  EXPECT_NE(refusal(dir + "/flag.hdf5").find("key 'terminals' row 2 is 2, not a flag"), std::string::npos);

  h5py("write-no-timeouts", dir + "/nt.hdf5");
  EXPECT_EQ(refusal(dir + "/nt.hdf5"), "");
}

TEST(Qlearning, PairsEachRowWithTheNextDroppingTimeLimitRowsAndTheLast) {
  D4rlData d = sample(6);
  d.terminals[1] = 1;  // kept, done
  d.timeouts[3] = 1;   // dropped: its successor is the next episode's start
  const TransitionBatch t = qlearning_transitions(d, 1000);
  ASSERT_EQ(t.size(), 4);  // rows 0, 1, 2, 4; row 5 has no successor
  const int rows[] = {0, 1, 2, 4};
  for (int c = 0; c < 4; ++c) {
    EXPECT_EQ(t.obs.col(c), d.observations.col(rows[c]));
    EXPECT_EQ(t.next_obs.col(c), d.observations.col(rows[c] + 1)) << "next_observations is not what D4RL reads";
    EXPECT_EQ(t.action(0, c), d.actions(0, rows[c]));
    EXPECT_EQ(t.reward(c), d.rewards(rows[c]));
    EXPECT_EQ(t.terminated(c), rows[c] == 1 ? 1.0f : 0.0f);
    EXPECT_EQ(t.truncated(c), 0.0f);
  }
}

TEST(Qlearning, WithoutTimeoutsCountsStepsAsD4rlDoes) {
  // Time limit 3. D4RL's counter restarts at 0 on a cut but at 1 after a terminal (it resets, then counts the
  // terminal row): rows 0 1 [2 cut] 3 4(terminal) 5 [6 cut] 7 8 [9 is last].
  D4rlData d = sample(10);
  d.timeouts.clear();
  d.terminals[4] = 1;
  const TransitionBatch t = qlearning_transitions(d, 3);
  const std::vector<float> kept_first_obs = {0, 1, 3, 4, 5, 7, 8};
  ASSERT_EQ(t.size(), static_cast<Eigen::Index>(kept_first_obs.size()));
  for (size_t c = 0; c < kept_first_obs.size(); ++c)
    EXPECT_EQ(t.obs(0, static_cast<Eigen::Index>(c)), kept_first_obs[c]);
}

TEST(StateNormalizer, IsTheMeanAndThePopulationStdPlusEpsilon) {
  Matrix s(2, 4);
  s << 1, 2, 3, 4,  //
      5, 5, 5, 5;
  const StateNormalizer n = StateNormalizer::fit(s);
  EXPECT_FLOAT_EQ(n.mean(0), 2.5f);
  EXPECT_FLOAT_EQ(n.scale(0), std::sqrt(1.25f) + 1e-3f);  // population std of 1..4
  EXPECT_FLOAT_EQ(n.scale(1), 1e-3f);                      // a constant dimension divides by eps alone
  n.apply(s);
  EXPECT_FLOAT_EQ(s(0, 0), (1 - 2.5f) / (std::sqrt(1.25f) + 1e-3f));
  EXPECT_FLOAT_EQ(s(1, 3), 0.0f);
}

TEST(ReferenceScores, AreD4rlsPerTaskFamily) {
  const auto hopper = d4rl_reference("Hopper-v2");
  ASSERT_TRUE(hopper);
  EXPECT_DOUBLE_EQ(normalized_score(*hopper, 3234.3), 100.0);
  EXPECT_DOUBLE_EQ(normalized_score(*hopper, -20.272305), 0.0);
  EXPECT_NEAR(normalized_score(*d4rl_reference("halfcheetah-v4"), 5927.41), 50.0, 1e-3);
  EXPECT_NEAR(normalized_score(*d4rl_reference("Walker2d-v3"), 4592.3), 100.0, 1e-9);
  EXPECT_NEAR(normalized_score(*d4rl_reference("Ant-v2"), -325.6), 0.0, 1e-9);
  EXPECT_FALSE(d4rl_reference("Humanoid-v2"));
}

}  // namespace
}  // namespace es::dataset
