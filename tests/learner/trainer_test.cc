// The single-process mode end to end on real Hopper physics: determinism for a seed, the run directory, resume.

#include "learner/trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/common/framed_file_util.h"
#include "tests/common/temp_dir.h"

namespace es {
namespace {

std::filesystem::path fresh_dir(const std::string& name) {
  static const test::TempDir scratch("es_trainer_test");  // removed when the process exits
  const auto dir = scratch.path() / name;
  std::filesystem::remove_all(dir);
  return dir;
}

TrainConfig short_run(const std::filesystem::path& dir, uint64_t seed) {
  TrainConfig c;
  c.env = "Hopper-v2";
  c.steps = 1500;
  c.exploration.start_steps = 500;
  c.eval_every = 500;
  c.eval_episodes = 2;
  c.batch_size = 64;
  c.log_every = 100;
  c.checkpoint_every = 0;
  c.seed = seed;
  c.td3.hidden = {32, 32};
  c.run_dir = dir.string();
  finalize(c);
  return c;
}

void train(const TrainConfig& c) {
  RunDir run(c.run_dir, !c.resume.empty());
  auto log = make_run_logger(run, "test-" + std::to_string(reinterpret_cast<uintptr_t>(&c)));
  Trainer trainer(c, run, log);
  std::atomic<bool> stop{false};
  trainer.run(stop);
}

// The short run in dir trained to `steps` (0: short_run's own), afresh or resuming the run there.
void train_to(const std::filesystem::path& dir, uint64_t seed, int64_t steps, bool resume) {
  TrainConfig c = short_run(dir, seed);
  if (steps > 0) c.steps = steps;
  if (resume) c.resume = dir.string();
  finalize(c);
  train(c);
}

// The CSV with its wall-clock columns blanked, since only they may differ between two runs of one seed.
std::string without_wall_columns(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string line, out, header;
  std::getline(in, header);
  std::vector<bool> drop;
  std::stringstream hs(header);
  for (std::string col; std::getline(hs, col, ',');)
    drop.push_back(col == "wall_s" || col == "updates_per_s" || col == "env_steps_per_s" || col == "update_ms");
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    size_t i = 0;
    for (std::string cell; std::getline(ls, cell, ','); ++i) out += (i < drop.size() && drop[i] ? "-" : cell) + ",";
    out += "\n";
  }
  return out;
}

TEST(Trainer, SameSeedGivesIdenticalMetricsDifferentSeedDoesNot) {
  const auto a = fresh_dir("a"), b = fresh_dir("b"), c = fresh_dir("c");
  train(short_run(a, 7));
  train(short_run(b, 7));
  train(short_run(c, 8));
  for (const char* f : {"eval.csv", "train.csv"}) {
    const std::string ra = without_wall_columns(a / f);
    EXPECT_GT(std::count(ra.begin(), ra.end(), '\n'), 3) << f << " has too few rows";
    EXPECT_EQ(ra, without_wall_columns(b / f)) << f << " differs between two runs of one seed";
    EXPECT_NE(ra, without_wall_columns(c / f)) << f << " is the same for another seed";
  }
  EXPECT_TRUE(std::filesystem::exists(a / "checkpoints" / "latest.ckpt"));
  EXPECT_TRUE(std::filesystem::exists(a / "log.txt"));
}

TEST(Trainer, OneAndTwoLearnerThreadsGiveIdenticalMetrics) {
  const auto one = fresh_dir("threads1"), two = fresh_dir("threads2");
  TrainConfig c1 = short_run(one, 9), c2 = short_run(two, 9);
  c1.td3.threads = 1;
  c2.td3.threads = 2;
  train(c1);
  train(c2);
  for (const char* f : {"eval.csv", "train.csv"}) {
    EXPECT_EQ(without_wall_columns(one / f), without_wall_columns(two / f)) << f << " depends on --threads";
  }
}

TEST(Trainer, ResumeContinuesTheRunAndAppendsToItsFiles) {
  const auto dir = fresh_dir("resume");
  train(short_run(dir, 3));
  train_to(dir, 3, 2500, /*resume=*/true);
  std::ifstream in(dir / "eval.csv");
  std::string line, last;
  int rows = 0;
  while (std::getline(in, line)) {
    last = line;
    ++rows;
  }
  EXPECT_EQ(rows, 1 + 6) << "header + evals at 0, 500, ..., 2500";
  EXPECT_EQ(last.substr(0, last.find(',')), "2500");
  EXPECT_EQ(last.substr(last.find(',') + 1, 4), "2000") << "updates continue from the checkpoint: " << last;
}

int lines_containing(const std::filesystem::path& file, const std::string& text) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += line.find(text) != std::string::npos;
  return n;
}

// Each checkpoint costs the whole replay on disk: the end of a run writes one only if the last periodic one does
// not already hold the final step, and a resume with nothing left to do writes none.
TEST(Trainer, WritesEachCheckpointOnce) {
  const auto dir = fresh_dir("checkpoints");
  TrainConfig c = short_run(dir, 5);
  c.checkpoint_every = 500;
  finalize(c);
  train(c);
  EXPECT_EQ(lines_containing(dir / "log.txt", "checkpoint written"), 3) << "at 500, 1000 and 1500 steps";
  TrainConfig again = c;
  again.resume = dir.string();
  finalize(again);
  train(again);
  EXPECT_EQ(lines_containing(dir / "log.txt", "checkpoint written"), 3);
  TrainConfig odd = short_run(fresh_dir("checkpoints-odd"), 5);
  odd.checkpoint_every = 400;
  finalize(odd);
  train(odd);
  EXPECT_EQ(lines_containing(odd.run_dir + std::string("/log.txt"), "checkpoint written"), 4)
      << "at 400, 800, 1200 and the final 1500";
}

// Stopped at 730 steps (mid-episode, mid train.csv window) and resumed, the run writes the same rows as one that
// never stopped: the checkpoint holds every piece of state the loop carries.
TEST(Trainer, ResumedRunMatchesAnUninterruptedOneBitForBit) {
  const auto whole = fresh_dir("whole"), split = fresh_dir("split");
  train(short_run(whole, 4));
  train_to(split, 4, 730, /*resume=*/false);
  train_to(split, 4, 0, /*resume=*/true);
  for (const char* f : {"eval.csv", "train.csv"}) {
    const std::string w = without_wall_columns(whole / f);
    EXPECT_GT(std::count(w.begin(), w.end(), '\n'), 3) << f << " has too few rows";
    EXPECT_EQ(w, without_wall_columns(split / f)) << f << " differs after a resume";
  }
}

// A run killed at 1200 steps after its checkpoint at 1000 (here: the 1000 checkpoint put back after running on)
// and resumed writes the same rows as one that never stopped: the rows from 1000 to 1200 stand once, not twice.
TEST(Trainer, RunResumedAfterACrashPastItsCheckpointMatchesAnUninterruptedOne) {
  const auto whole = fresh_dir("whole-crash"), crashed = fresh_dir("crashed");
  train(short_run(whole, 6));
  train_to(crashed, 6, 1000, /*resume=*/false);
  const auto checkpoint = crashed / "checkpoints" / "latest.ckpt", kept = crashed / "at-1000.ckpt";
  std::filesystem::copy_file(checkpoint, kept);
  train_to(crashed, 6, 1200, /*resume=*/true);
  std::filesystem::copy_file(kept, checkpoint, std::filesystem::copy_options::overwrite_existing);
  train_to(crashed, 6, 0, /*resume=*/true);
  for (const char* f : {"eval.csv", "train.csv"})
    EXPECT_EQ(without_wall_columns(whole / f), without_wall_columns(crashed / f)) << f << " differs";
  EXPECT_EQ(lines_containing(crashed / "log.txt", "dropped"), 1);
}

TEST(TrainConfig, McqTakesItsReferencesPolicyClampsAndSacKeepsItsOwn) {
  TrainConfig mcq;
  mcq.algo = "mcq";
  mcq.dataset = "hopper-medium-v2.hdf5";
  finalize(mcq);
  EXPECT_EQ(mcq.sac.head.log_std_min, -5.0f);
  EXPECT_EQ(mcq.sac.head.log_std_max, 2.0f);
  EXPECT_EQ(mcq.sac.head.mean_bound, 9.0f);
  for (const char* algo : {"sac", "redq"}) {
    TrainConfig sac;
    sac.algo = algo;
    finalize(sac);
    EXPECT_EQ(sac.sac.head.log_std_min, -20.0f) << algo;
    EXPECT_TRUE(std::isinf(sac.sac.head.mean_bound)) << algo;
  }
}

TEST(Trainer, RefusesToOverwriteAnExistingRun) {
  const auto dir = fresh_dir("twice");
  train(short_run(dir, 1));
  EXPECT_THROW(train(short_run(dir, 1)), std::runtime_error);
}

// A copy of the models with one friction changed: Hopper-v2 still, stepping differently.
std::filesystem::path slippery_models(const std::filesystem::path& dir) {
  const char* models = std::getenv("ES_MODEL_DIR");  // ctest sets it
  if (models == nullptr) throw std::runtime_error("ES_MODEL_DIR is not set: run this test through ctest");
  std::filesystem::copy(models, dir);
  std::ifstream in(dir / "hopper.xml");
  std::string xml{std::istreambuf_iterator<char>(in), {}};
  const size_t at = xml.find("friction=\"2.0\"");
  EXPECT_NE(at, std::string::npos);
  xml.replace(at, 14, "friction=\"1.9\"");
  std::ofstream(dir / "hopper.xml", std::ios::trunc) << xml;
  return dir;
}

TEST(Trainer, RefusesACheckpointOfAnotherEnvDigestUnlessToldToGoOn) {
  const auto dir = fresh_dir("digest");
  train(short_run(dir, 1));
  TrainConfig other = short_run(dir, 1);
  other.resume = dir.string();
  other.steps = 2000;
  other.model_dir = slippery_models(fresh_dir("slippery-models")).string();
  try {
    train(other);
    FAIL() << "a checkpoint of another model was resumed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("the checkpoint comes from an env of digest"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--accept-env-change"), std::string::npos) << e.what();
  }
  other.accept_env_change = true;
  train(other);
  EXPECT_EQ(lines_containing(dir / "log.txt", "going on (--accept-env-change)"), 1);
  EXPECT_EQ(lines_containing(dir / "log.txt", "resumed from"), 1);
}

TEST(Trainer, ResumesAVersion3CheckpointWhichHasNoDigest) {
  const auto dir = fresh_dir("version3");
  train(short_run(dir, 1));
  const std::string ckpt = (dir / "checkpoints" / "latest.ckpt").string();
  // Version 3 had no digest: the 4 bytes after the env id and algorithm (u64 length, then "Hopper-v2" and "td3") go.
  std::string file = test::file_bytes(ckpt);
  file.erase(test::kFrameHeaderBytes + 8 + 9 + 8 + 3, 4);
  test::write_reframed(ckpt, file, 3);
  TrainConfig more = short_run(dir, 1);
  more.resume = dir.string();
  more.steps = 2000;
  more.model_dir = slippery_models(fresh_dir("slippery-models-3")).string();  // compared with nothing
  train(more);
  EXPECT_EQ(lines_containing(dir / "log.txt", "resumed from"), 1);
}

TEST(Trainer, RefusesACheckpointOfAnotherEnsemble) {
  const auto dir = fresh_dir("mismatch");
  train(short_run(dir, 1));
  TrainConfig other = short_run(dir, 1);
  other.resume = dir.string();
  other.td3.critics = 3;
  other.steps = 2000;
  finalize(other);
  EXPECT_THROW(train(other), std::runtime_error);
}

}  // namespace
}  // namespace es
