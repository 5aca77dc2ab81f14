#include "replay/rate_limiter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>
#include <vector>

#include "common/rng.h"

namespace es {
namespace {

TEST(RateLimiter, FollowsTheDocumentedFormulasAtTheEdges) {
  // offset = 100 * 2 = 200, min_diff = 150, max_diff = 250.
  RateLimiter l({.min_size_to_sample = 100, .samples_per_insert = 2, .error_buffer = 50});
  EXPECT_EQ(l.min_diff(), 150);
  EXPECT_EQ(l.max_diff(), 250);
  EXPECT_EQ(l.max_sample_batch(), 100);
  EXPECT_FALSE(l.can_sample(0, 1)) << "nothing stored";
  l.inserted(99);
  EXPECT_FALSE(l.can_sample(99, 1)) << "one short of the min size";
  l.inserted(1);  // diff = 200
  EXPECT_TRUE(l.can_sample(100, 50)) << "200 - 50 = 150 = min_diff";
  EXPECT_FALSE(l.can_sample(100, 51));
  l.inserted(25);  // diff = 250 = max_diff: still allowed
  EXPECT_TRUE(l.can_insert(125));
  l.inserted(1);  // diff = 252
  EXPECT_FALSE(l.can_insert(126));
  EXPECT_TRUE(l.can_sample(126, 100)) << "a refused insert leaves room for any batch up to max_sample_batch";
  l.sampled(2);  // diff = 250
  EXPECT_TRUE(l.can_insert(126));
}

TEST(RateLimiter, InsertsAreAlwaysAllowedBelowTheMinSize) {
  RateLimiter l({.min_size_to_sample = 10, .samples_per_insert = 1000, .error_buffer = 1});
  l.inserted(1'000'000);  // diff far above max_diff...
  EXPECT_TRUE(l.can_insert(9)) << "...but the buffer (which may have been emptied or be tiny) holds only 9";
  EXPECT_FALSE(l.can_insert(10));
}

TEST(RateLimiter, RefusesConfigsThatCouldNeverSample) {
  EXPECT_THROW(RateLimiter({.min_size_to_sample = 0}), std::invalid_argument);
  EXPECT_THROW(RateLimiter({.samples_per_insert = 0}), std::invalid_argument);
  EXPECT_THROW(RateLimiter({.samples_per_insert = -1}), std::invalid_argument);
  EXPECT_THROW(RateLimiter({.error_buffer = 0.25}), std::invalid_argument);
}

// One simulated run: each inserter has its own batch size; at every tick a random one of them or the sampler
// tries its next operation and proceeds if the limiter allows it. Checks the limiter's bound at every step and
// returns sampled / inserted after the warm-up.
double simulate(const RateLimiterConfig& config, const std::vector<int64_t>& insert_sizes, int64_t sample_batch,
                int64_t ticks, uint64_t seed) {
  RateLimiter l(config);
  Rng rng(seed);
  int64_t size = 0, inserted = 0, sampled = 0;
  const int64_t largest_insert = *std::max_element(insert_sizes.begin(), insert_sizes.end());
  for (int64_t t = 0; t < ticks; ++t) {
    const auto who = rng.below(insert_sizes.size() + 1);
    const bool can_insert = l.can_insert(size), can_sample = l.can_sample(size, sample_batch);
    EXPECT_TRUE(can_insert || can_sample) << "deadlock at tick " << t << ", diff " << l.diff();
    if (who < insert_sizes.size()) {
      if (!can_insert) continue;
      l.inserted(insert_sizes[who]);
      size += insert_sizes[who];
      inserted += insert_sizes[who];
    } else {
      if (!can_sample) continue;
      l.sampled(sample_batch);
      sampled += sample_batch;
    }
    if (size >= config.min_size_to_sample) {
      // The header's bound: within the error buffer, plus one insert's overshoot above.
      EXPECT_GE(l.diff(), l.min_diff()) << "tick " << t;
      EXPECT_LE(l.diff(), l.max_diff() + static_cast<double>(largest_insert) * config.samples_per_insert)
          << "tick " << t;
    }
  }
  return static_cast<double>(sampled) / static_cast<double>(inserted - config.min_size_to_sample);
}

TEST(RateLimiter, HoldsTheRatioWithOneInserter) {
  const RateLimiterConfig c{.min_size_to_sample = 1000, .samples_per_insert = 256, .error_buffer = 256 * 100};
  EXPECT_NEAR(simulate(c, {100}, 256, 200'000, 1), 256, 256 * 0.01);
}

TEST(RateLimiter, HoldsTheRatioWithFourInsertersOfDifferentBatchSizes) {
  const RateLimiterConfig c{.min_size_to_sample = 500, .samples_per_insert = 4, .error_buffer = 200};
  EXPECT_NEAR(simulate(c, {1, 7, 50, 64}, 32, 400'000, 2), 4, 4 * 0.01);
}

TEST(RateLimiter, FractionalRatioAndTightestToleranceNeverDeadlock) {
  // error_buffer = batch / 2 is the smallest that still lets every batch through; 0.3 samples per insert means
  // the sampler waits for several inserts between batches.
  const RateLimiterConfig c{.min_size_to_sample = 10, .samples_per_insert = 0.3, .error_buffer = 16};
  EXPECT_NEAR(simulate(c, {3, 5}, 32, 200'000, 3), 0.3, 0.3 * 0.02);
}

TEST(RateLimiter, RandomConfigsAndStatesNeverDeadlock) {
  Rng rng(4);
  for (int trial = 0; trial < 2000; ++trial) {
    const int64_t batch = 1 + static_cast<int64_t>(rng.below(512));
    RateLimiter l({.min_size_to_sample = 1 + static_cast<int64_t>(rng.below(1000)),
                   .samples_per_insert = rng.uniform(0.01, 1000),
                   .error_buffer = static_cast<double>(batch) / 2 + rng.uniform(0, 1e4)});
    l.inserted(static_cast<int64_t>(rng.below(1'000'000)));
    l.sampled(static_cast<int64_t>(rng.below(1'000'000'000)));
    const auto size = static_cast<int64_t>(rng.below(2000));
    ASSERT_TRUE(l.can_insert(size) || l.can_sample(size, batch))
        << "trial " << trial << ": diff " << l.diff() << " in [" << l.min_diff() << ", " << l.max_diff() << "]";
  }
}

TEST(RateLimiter, SaveLoadRestoresTheCounters) {
  const RateLimiterConfig c{.min_size_to_sample = 10, .samples_per_insert = 8, .error_buffer = 100};
  RateLimiter a(c);
  a.inserted(1234);
  a.sampled(5678);
  std::stringstream s;
  BinaryWriter w(s);
  a.save(w);
  RateLimiter b(c);
  BinaryReader r(s, "limiter");
  b.load(r);
  EXPECT_EQ(b.inserts(), 1234);
  EXPECT_EQ(b.samples(), 5678);
  EXPECT_EQ(b.diff(), a.diff());
}

TEST(RateLimiter, LoadingUnderAnotherRatioKeepsTheBalance) {
  RateLimiter a({.min_size_to_sample = 10, .samples_per_insert = 8, .error_buffer = 100});
  a.inserted(1000);
  a.sampled(7900);  // diff = 100
  std::stringstream s;
  BinaryWriter w(s);
  a.save(w);
  RateLimiter b({.min_size_to_sample = 10, .samples_per_insert = 2, .error_buffer = 100});
  BinaryReader r(s, "limiter");
  b.load(r);
  EXPECT_EQ(b.inserts(), 1000);
  EXPECT_EQ(b.diff(), 100);
}

TEST(RateLimiter, LoadRefusesTruncatedOrInvalidCounters) {
  RateLimiter l({});
  std::stringstream truncated(std::string(12, '\0'));
  BinaryReader r1(truncated, "limiter");
  EXPECT_THROW(l.load(r1), std::runtime_error);
  std::stringstream s;
  BinaryWriter w(s);
  w.pod<double>(-1.0);
  w.pod<int64_t>(1);
  w.pod<int64_t>(1);
  BinaryReader r2(s, "limiter");
  EXPECT_THROW(l.load(r2), std::runtime_error);
}

}  // namespace
}  // namespace es
