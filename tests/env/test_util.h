#pragma once
// Helpers shared by the env tests.

#include <unistd.h>

#include <array>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "common/env/hopper.h"

namespace es::env::testing {

// Hopper's qpos0: rootz has ref 1.25, everything else starts at 0.
constexpr std::array<double, 6> kHopperQpos0 = {0.0, 1.25, 0.0, 0.0, 0.0, 0.0};
constexpr std::array<double, 6> kZeroQvel = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};

// Option builders: designated initializers that skip members trip GCC 12's -Wmissing-field-initializers.
inline EnvOptions noise_options(double reset_noise_scale) {
  EnvOptions o;
  o.reset_noise_scale = reset_noise_scale;
  return o;
}
inline EnvOptions path_options(const std::string& model_path) {
  EnvOptions o;
  o.model_path = model_path;
  return o;
}
inline EnvOptions dir_options(const std::string& model_dir) {
  EnvOptions o;
  o.model_dir = model_dir;
  return o;
}

inline std::unique_ptr<Hopper> make_hopper(const EnvOptions& options = {}) {
  return std::make_unique<Hopper>("Hopper-v2", options);
}

// A fresh directory, unique per process (ctest may run tests in parallel), removed on destruction.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("es_env_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

inline std::string read_file(const std::filesystem::path& path) {
  std::ostringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

}  // namespace es::env::testing
