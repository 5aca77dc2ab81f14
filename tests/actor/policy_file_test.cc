#include "common/policy_file.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "common/rng.h"

namespace es {
namespace {

namespace fs = std::filesystem;

Policy random_policy(int obs_dim, int act_dim, bool gaussian, uint64_t seed, std::vector<int> hidden = {}) {
  const std::vector<double> lo(act_dim, -0.4), hi(act_dim, 0.8);
  if (hidden.empty()) hidden = gaussian ? std::vector<int>{8, 8} : std::vector<int>{8};
  const nn::MlpSpec spec =
      gaussian ? gaussian_policy_spec(obs_dim, act_dim, hidden) : deterministic_policy_spec(obs_dim, act_dim, hidden);
  Policy p(spec, ActionBox(lo, hi));
  Rng rng(seed);
  std::vector<float> params(static_cast<size_t>(p.num_params()));
  for (float& v : params) v = static_cast<float>(rng.uniform(-0.5, 0.5));
  p.set_params(params);
  return p;
}

std::vector<double> act(Policy& p, std::vector<double> obs) {
  std::vector<double> a(static_cast<size_t>(p.act_dim()));
  p.act(obs, a);
  return a;
}

TEST(Policy, NormalizedInputsAreWhatTheNetworkSees) {
  Policy plain = random_policy(3, 2, false, 1);
  Policy normalized = plain;
  Vector mean(3), scale(3);
  mean << 1.0f, -2.0f, 0.5f;
  scale << 2.0f, 0.25f, 1.0f;
  normalized.normalize_inputs(mean, scale);
  EXPECT_EQ(act(normalized, {3.0, -1.0, 0.5}), act(plain, {1.0, 4.0, 0.0}));
  EXPECT_THROW(normalized.normalize_inputs(Vector::Zero(2), Vector::Ones(2)), std::invalid_argument);
}

// An actor acting for n envs at once takes each action bit for bit as for its observation alone, for the output
// widths of the tasks (Hopper 3, HalfCheetah 6, Ant 8, Humanoid 17; a Gaussian head's mean and log-std twice that).
TEST(Policy, ABatchOfObservationsActsAsEachObservationAlone) {
  for (const int act_dim : {3, 6, 8, 17}) {
    for (const bool gaussian : {false, true}) {
      Policy p = random_policy(11, act_dim, gaussian, 7, {64, 64});
      Rng rng(8);
      std::vector<double> obs(4 * 11), batch(4 * static_cast<size_t>(act_dim));
      for (double& x : obs) x = rng.uniform(-2.0, 2.0);
      for (const int n : {2, 3, 4}) {
        p.act({obs.data(), 11 * static_cast<size_t>(n)}, n, {batch.data(), static_cast<size_t>(n * act_dim)});
        for (int e = 0; e < n; ++e) {
          const std::vector<double> alone = act(p, {obs.begin() + e * 11, obs.begin() + (e + 1) * 11});
          EXPECT_TRUE(std::equal(alone.begin(), alone.end(), batch.begin() + e * act_dim))
              << "act " << act_dim << (gaussian ? " gaussian" : "") << ", env " << e << " of " << n;
        }
      }
    }
  }
}

class PolicyFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path = (fs::temp_directory_path() / ("es_policy_" + std::to_string(::getpid()) + ".bin")).string();
  }
  void TearDown() override { fs::remove(path); }
  std::string path;
};

TEST_F(PolicyFileTest, RoundTripsTheHeadTheBoxTheNormalizationAndTheWeights) {
  for (const bool gaussian : {false, true}) {
    Policy p = random_policy(4, 3, gaussian, 2);
    Vector mean = Vector::LinSpaced(4, -1.0f, 1.0f), scale = Vector::Constant(4, 0.5f);
    p.normalize_inputs(mean, scale);
    write_policy_file(path, "Hopper-v2", p);
    PolicyFile read = read_policy_file(path);
    EXPECT_EQ(read.env_id, "Hopper-v2");
    EXPECT_EQ(read.policy.head(), p.head());
    EXPECT_EQ(read.policy.box().low, p.box().low);
    EXPECT_EQ(read.policy.box().high, p.box().high);
    EXPECT_EQ(read.policy.input_mean(), mean);
    EXPECT_EQ(read.policy.input_scale(), scale);
    EXPECT_EQ(Vector(read.policy.params()), Vector(p.params()));
    EXPECT_EQ(act(read.policy, {0.1, 0.2, -0.3, 0.4}), act(p, {0.1, 0.2, -0.3, 0.4}));
  }
  write_policy_file(path, "Ant-v2", random_policy(2, 1, false, 3));  // unnormalized
  EXPECT_EQ(read_policy_file(path).policy.input_mean().size(), 0);
}

TEST_F(PolicyFileTest, RefusesAMissingOrDamagedFileNamingIt) {
  EXPECT_THROW(read_policy_file(path), std::runtime_error);
  write_policy_file(path, "Hopper-v2", random_policy(3, 2, false, 4));
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(-3, std::ios::end);
  f.put('\x7f');
  f.close();
  try {
    read_policy_file(path);
    FAIL() << "a damaged policy file was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace es
