#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "learner/command_line.h"

namespace es {
namespace {

// write_config for a run at `steps` total steps, as es-learner writes it at its start.
void write_config_at(const RunDir& run, const std::string& steps) {
  TrainConfig config;
  CLI::App app;
  add_train_flags(app, config);
  std::vector<std::string> args{"--steps", steps};  // CLI11 parses a reversed vector
  std::reverse(args.begin(), args.end());
  app.parse(args);
  write_config(run, app);
}

std::string read_all(std::istream& in) {
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(WriteConfig, PutsTheNewFileInPlaceWholeSoThatAReaderNeverSeesItHalfWritten) {
  const auto dir = std::filesystem::temp_directory_path() / ("es_command_line_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const RunDir run(dir.string(), /*resume=*/false);
  write_config_at(run, "1000");
  // A reader that opened the file before the rewrite (es-replay reading it while es-learner writes it) reads the
  // old file to its end; a rewrite in place would truncate it under the reader.
  std::ifstream before(run.file("config.toml"));
  write_config_at(run, "2000");
  const std::string old_text = read_all(before);
  std::ifstream after(run.file("config.toml"));
  const std::string new_text = read_all(after);
  EXPECT_NE(old_text.find("steps=1000"), std::string::npos) << old_text;
  EXPECT_NE(new_text.find("steps=2000"), std::string::npos) << new_text;
  EXPECT_EQ(old_text.size(), new_text.size()) << "the same keys, one value changed";
  EXPECT_FALSE(std::filesystem::exists(run.file("config.toml.tmp")));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace es
