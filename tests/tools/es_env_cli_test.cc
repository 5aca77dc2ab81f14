// es-env, run as a separate process: the CSV it prints (header, rows, the reset row, where it stops) must match
// the env stepped in-process bit for bit, and bad input must end in one clear error line and a non-zero exit.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "common/env/env.h"
#include "tests/env/test_util.h"

#ifndef ES_ENV_BINARY
#error "ES_ENV_BINARY must be defined by the build (tests/tools/CMakeLists.txt)"
#endif

namespace es::env {
namespace {

using testing::make_mujoco_env;
using testing::qpos0_of;
using testing::read_file;
using testing::TempDir;
using testing::write_file;

struct Outcome {
  int exit_code = -1;  // -1 when the process did not exit normally (a signal)
  std::string out, err;
};

Outcome es_env(const std::string& args) {
  TempDir dir;
  const std::string out = (dir.path() / "out").string(), err = (dir.path() / "err").string();
  const int status = std::system((std::string(ES_ENV_BINARY) + " " + args + " >" + out + " 2>" + err).c_str());
  Outcome r;
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<double> numbers_of(const std::string& row) {
  std::vector<double> values;
  std::istringstream in(row);
  for (std::string cell; std::getline(in, cell, ',');) values.push_back(std::strtod(cell.c_str(), nullptr));
  return values;
}

// Parsed data rows: step, obs..., reward, terminated, truncated.
std::vector<std::vector<double>> rows_of(const Outcome& r) {
  std::vector<std::vector<double>> rows;
  const std::vector<std::string> lines = lines_of(r.out);
  for (size_t i = 1; i < lines.size(); ++i) rows.push_back(numbers_of(lines[i]));
  return rows;
}

TEST(EsEnvCli, HeaderNamesEveryColumn) {
  const Outcome r = es_env("--env Hopper-v2 --seed 0 --random 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const std::vector<std::string> lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 7u) << "header, the reset row and one row per action";
  EXPECT_EQ(lines[0], "step,obs_0,obs_1,obs_2,obs_3,obs_4,obs_5,obs_6,obs_7,obs_8,obs_9,obs_10,reward,terminated,"
                      "truncated");
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<double> row = numbers_of(lines[i]);
    ASSERT_EQ(row.size(), 15u) << lines[i];
    EXPECT_EQ(row[0], static_cast<double>(i - 1));
  }
}

TEST(EsEnvCli, ZeroNoiseResetRowIsTheQpos0Observation) {
  for (const char* id : {"Hopper-v2", "Walker2d-v2", "HalfCheetah-v2", "Ant-v2", "Humanoid-v2", "HumanoidStandup-v2"}) {
    SCOPED_TRACE(id);
    const Outcome r = es_env(std::string("--env ") + id + " --seed 3 --reset-noise 0 --random 0");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto rows = rows_of(r);
    ASSERT_EQ(rows.size(), 1u);

    auto env = make_mujoco_env(id);
    std::vector<double> expected(env->spec().obs_dim);
    env->set_state(qpos0_of(*env), std::vector<double>(env->model()->nv, 0.0));
    env->observe(expected);
    ASSERT_EQ(rows[0].size(), expected.size() + 4);
    EXPECT_EQ(rows[0][0], 0.0);
    EXPECT_EQ(std::vector<double>(rows[0].begin() + 1, rows[0].end() - 3), expected);
    EXPECT_EQ(rows[0][expected.size() + 1], 0.0) << "reward";
    EXPECT_EQ(rows[0][expected.size() + 2], 0.0) << "terminated";
    EXPECT_EQ(rows[0][expected.size() + 3], 0.0) << "truncated";
  }
}

// Steps the env in-process through the same actions and compares every printed number exactly (%.17g
// round-trips).
void expect_matches_in_process(const std::string& id, uint64_t seed, const EnvOptions& options,
                               const std::vector<std::vector<double>>& actions, const Outcome& r) {
  auto env = make_env(id, options);
  const int n = env->spec().obs_dim;
  std::vector<double> obs(n);
  Rng rng(seed);
  env->reset(rng, obs);
  const auto rows = rows_of(r);
  ASSERT_GE(rows.size(), 1u);
  EXPECT_EQ(std::vector<double>(rows[0].begin() + 1, rows[0].begin() + 1 + n), obs);
  size_t t = 0;
  for (; t < actions.size(); ++t) {
    const StepResult s = env->step(actions[t], obs);
    ASSERT_LT(t + 1, rows.size()) << "missing row " << t + 1;
    const std::vector<double>& row = rows[t + 1];
    ASSERT_EQ(row.size(), static_cast<size_t>(n + 4));
    EXPECT_EQ(row[0], static_cast<double>(t + 1));
    ASSERT_EQ(std::vector<double>(row.begin() + 1, row.begin() + 1 + n), obs) << "row " << t + 1;
    ASSERT_EQ(row[n + 1], s.reward) << "row " << t + 1;
    ASSERT_EQ(row[n + 2], s.terminated ? 1.0 : 0.0);
    ASSERT_EQ(row[n + 3], s.truncated ? 1.0 : 0.0);
    if (s.terminated || s.truncated) break;
  }
  EXPECT_EQ(rows.size(), std::min(t + 1, actions.size()) + 1) << "no rows after the episode ends";
}

TEST(EsEnvCli, ActionFileRolloutMatchesTheEnvBitForBit) {
  TempDir dir;
  Rng rng(21);
  std::vector<std::vector<double>> actions(30, std::vector<double>(8));
  std::ostringstream file;
  file.precision(17);
  for (size_t t = 0; t < actions.size(); ++t) {
    for (int i = 0; i < 8; ++i) {
      actions[t][i] = rng.uniform(-1.2, 1.2);
      // Mixed separators, as the format allows: commas, spaces, tabs, and a blank line now and then.
      file << actions[t][i] << (i == 7 ? "" : t % 3 == 0 ? ", " : t % 3 == 1 ? "\t" : " ");
    }
    file << (t % 10 == 4 ? "\n\n" : "\n");
  }
  write_file(dir.path() / "actions.txt", file.str());
  const std::string path = (dir.path() / "actions.txt").string();

  const Outcome plain = es_env("--env Ant-v2 --seed 5 --actions " + path);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  expect_matches_in_process("Ant-v2", 5, EnvOptions{}, actions, plain);

  const Outcome forces = es_env("--env Ant-v2 --seed 5 --contact-forces --actions " + path);
  ASSERT_EQ(forces.exit_code, 0) << forces.err;
  expect_matches_in_process("Ant-v2", 5, testing::contact_options(true), actions, forces);
  EXPECT_NE(forces.out, plain.out) << "--contact-forces must reach the env";
}

TEST(EsEnvCli, StopsWhenTheEpisodeTerminates) {
  const Outcome r = es_env("--env Hopper-v2 --seed 1 --random 1000");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = rows_of(r);
  ASSERT_GT(rows.size(), 2u);
  ASSERT_LT(rows.size(), 1001u) << "uniform random actions topple the hopper well before the time limit";
  EXPECT_EQ(rows.back()[13], 1.0) << "the last row is the terminal step";
  for (size_t i = 0; i + 1 < rows.size(); ++i) EXPECT_EQ(rows[i][13], 0.0) << "row " << i;
}

TEST(EsEnvCli, StopsAtTheTimeLimit) {
  const Outcome r = es_env("--env HalfCheetah-v2 --seed 1 --random 5000");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = rows_of(r);
  ASSERT_EQ(rows.size(), 1001u);
  EXPECT_EQ(rows.back()[0], 1000.0);
  EXPECT_EQ(rows.back()[20], 1.0) << "truncated";
  EXPECT_EQ(rows.back()[19], 0.0) << "not terminated";
}

TEST(EsEnvCli, RandomAndFileRunsOfOneSeedStartAlike) {
  TempDir dir;
  write_file(dir.path() / "a.txt", "0 0 0\n");
  const Outcome file_run = es_env("--env Hopper-v2 --seed 8 --actions " + (dir.path() / "a.txt").string());
  const Outcome random_run = es_env("--env Hopper-v2 --seed 8 --random 1");
  ASSERT_EQ(file_run.exit_code, 0) << file_run.err;
  ASSERT_EQ(random_run.exit_code, 0) << random_run.err;
  EXPECT_EQ(lines_of(file_run.out)[1], lines_of(random_run.out)[1]);
  EXPECT_NE(lines_of(file_run.out)[1], lines_of(es_env("--env Hopper-v2 --seed 9 --random 0").out)[1]);
}

// Episode e of --random-policy is the --random rollout of seed + e, played to its end.
TEST(EsEnvCli, RandomPolicyAveragesTheRandomRolloutsOfItsSeeds) {
  const Outcome r = es_env("--env Hopper-v2 --seed 3 --random-policy 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 2u) << r.out;
  EXPECT_EQ(lines[0], "episodes,return_mean,return_std,length_mean");
  std::vector<double> returns;
  double steps = 0;
  for (int seed : {3, 4, 5}) {
    const auto rows = rows_of(es_env("--env Hopper-v2 --random 1000 --seed " + std::to_string(seed)));
    double ret = 0;
    for (size_t i = 1; i < rows.size(); ++i) ret += rows[i][12];
    returns.push_back(ret);
    steps += static_cast<double>(rows.size() - 1);
  }
  const double mean = (returns[0] + returns[1] + returns[2]) / 3;
  double var = 0;
  for (double x : returns) var += (x - mean) * (x - mean) / 3;
  const std::vector<double> got = numbers_of(lines[1]);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[0], 3.0);
  EXPECT_NEAR(got[1], mean, 1e-5);
  EXPECT_NEAR(got[2], std::sqrt(var), 1e-5);
  EXPECT_NEAR(got[3], steps / 3, 0.05);
  EXPECT_GT(std::sqrt(var), 0.0) << "three seeds, three different episodes";
}

// A refused run: a non-zero exit (not a crash), nothing on stdout, exactly one stderr line containing each part.
void expect_error(const std::string& args, const std::vector<std::string>& parts) {
  SCOPED_TRACE("es-env " + args);
  const Outcome r = es_env(args);
  EXPECT_GT(r.exit_code, 0);
  EXPECT_EQ(r.out, "");
  const std::vector<std::string> lines = lines_of(r.err);
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_EQ(lines[0].rfind("es-env: error: ", 0), 0u) << lines[0];
  for (const std::string& part : parts) EXPECT_NE(lines[0].find(part), std::string::npos) << lines[0];
}

TEST(EsEnvCli, BadActionLinesNameTheFileAndLine) {
  TempDir dir;
  const auto file = [&](const std::string& name, const std::string& text) {
    write_file(dir.path() / name, text);
    return (dir.path() / name).string();
  };
  const std::string short_line = file("short.txt", "0 0 0\n0.1, 0.2, 0.3\n0.5 0.5\n0 0 0\n");
  expect_error("--env Hopper-v2 --actions " + short_line, {short_line + ":3", "expected 3", "found 2"});
  const std::string long_line = file("long.txt", "\n0 0 0 0\n");
  expect_error("--env Hopper-v2 --actions " + long_line, {long_line + ":2", "expected 3", "found 4"});
  const std::string word = file("word.txt", "0 0 0\n0 abc 0\n");
  expect_error("--env Hopper-v2 --actions " + word, {word + ":2", "'abc' is not a number"});
  const std::string glued = file("glued.txt", "0 0.5x 0\n");
  expect_error("--env Hopper-v2 --actions " + glued, {glued + ":1", "'0.5x' is not a number"});
  const std::string nan = file("nan.txt", "0 0 nan\n");
  expect_error("--env Hopper-v2 --actions " + nan, {nan + ":1", "value 3", "NaN"});
  const std::string inf = file("inf.txt", "0 0 0\n0 0 0\n-inf 0 0\n");
  expect_error("--env Hopper-v2 --actions " + inf, {inf + ":3", "value 1", "infinite"});
  const std::string huge = file("huge.txt", "1e999 0 0\n");
  expect_error("--env Hopper-v2 --actions " + huge, {huge + ":1", "infinite"});
}

std::vector<double> words_of(const std::string& line) {
  std::vector<double> values;
  std::istringstream in(line);
  for (double v; in >> v;) values.push_back(v);
  return values;
}

// --serve answers each request line with one reply line: what a peer in another language trains against.
TEST(EsEnvCli, ServeStepsTheEnvBitForBitAndSurvivesBadRequests) {
  TempDir dir;
  std::ostringstream requests;
  requests.precision(17);
  requests << "step 0 0 0\nreset\n";
  Rng action_rng(4);
  std::vector<std::vector<double>> actions(12, std::vector<double>(3));
  for (size_t t = 0; t < actions.size(); ++t) {
    for (double& a : actions[t]) a = action_rng.uniform(-1, 1);
    requests << "step " << actions[t][0] << " " << actions[t][1] << " " << actions[t][2] << "\n";
    if (t == 5) requests << "step 1 2\nhop\nstep nan 0 0\n";
  }
  write_file(dir.path() / "requests.txt", requests.str());
  const Outcome r = es_env("--env Hopper-v2 --seed 9 --serve <" + (dir.path() / "requests.txt").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = lines_of(r.out);
  ASSERT_EQ(lines.size(), 1 + 2 + actions.size() + 3);
  EXPECT_EQ(lines[0], "spec 11 3 -1 -1 -1 1 1 1");
  EXPECT_TRUE(lines[1].starts_with("error: ")) << "a step before any reset is refused: " << lines[1];

  auto env = make_env("Hopper-v2");
  Rng rng(9);
  std::vector<double> obs(11);
  env->reset(rng, obs);
  EXPECT_EQ(words_of(lines[2]), obs);
  size_t line = 3;
  for (size_t t = 0; t < actions.size(); ++t, ++line) {
    const StepResult step = env->step(actions[t], obs);
    std::vector<double> expected = obs;
    expected.insert(expected.end(), {step.reward, step.terminated ? 1.0 : 0.0, step.truncated ? 1.0 : 0.0});
    EXPECT_EQ(words_of(lines[line]), expected) << "step " << t;
    if (t == 5) {
      EXPECT_NE(lines[++line].find("expected 3 action values, found 2"), std::string::npos) << lines[line];
      EXPECT_NE(lines[++line].find("expected 'reset' or 'step <action>'"), std::string::npos) << lines[line];
      EXPECT_NE(lines[++line].find("NaN or infinite"), std::string::npos) << lines[line];
    }
  }
}

TEST(EsEnvCli, BadArgumentsAreOneLineEach) {
  expect_error("--env Ant-v4 --random 1", {"unknown env 'Ant-v4'", "known: Hopper-v2", "Ant-v3"});
  expect_error("--env Hopper-v2 --actions /nonexistent/es-rl/actions.txt",
               {"cannot open action file '/nonexistent/es-rl/actions.txt'"});
  expect_error("--env Hopper-v2", {"--actions FILE, --random N, --random-policy N or --serve"});
  expect_error("--env Hopper-v2 --random-policy 0", {"--random-policy must be 1 or more"});
  expect_error("--env Hopper-v2 --random-policy 2 --random 5", {"excludes"});
  expect_error("--env Hopper-v2 --random 1 --actions x.txt", {"excludes"});
  expect_error("--env Hopper-v2 --random -3", {"--random must be 0 or more"});
  expect_error("--env Hopper-v2 --random 1.5", {"--random"});
  expect_error("--env Hopper-v2 --reset-noise -1 --random 1", {"--reset-noise must be a finite number"});
  expect_error("--env Hopper-v2 --reset-noise nan --random 1", {"--reset-noise must be a finite number"});
  expect_error("--env Hopper-v2 --seed -1 --random 1", {"--seed", "must not be negative"});
  expect_error("--random 1", {"--env"});
  expect_error("--env Walker2d-v2 --model-dir /nonexistent/models --random 1",
               {"/nonexistent/models/walker2d.xml", "no such file"});
  TempDir dir;
  write_file(dir.path() / "hopper.xml", "<mujoco><worldbody><body name='x'><geom type='capsule'\n");
  expect_error("--env Hopper-v2 --random 1 --model-dir " + dir.path().string(), {"hopper.xml"});
}

TEST(EsEnvCli, HelpListsTheOptions) {
  const Outcome r = es_env("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* flag : {"--env", "--seed", "--actions", "--random", "--reset-noise", "--model-dir",
                           "--contact-forces", "--random-policy"}) {
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  }
}

}  // namespace
}  // namespace es::env
