#include "common/nn/thread_pool.h"

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace es::nn {
namespace {

TEST(ThreadPool, RunsEveryPartOnceAndWaitsForAll) {
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.size(), threads);
    std::vector<int> runs(threads, 0);
    for (int round = 0; round < 2000; ++round) {
      pool.run([&](int part, int parts) {
        EXPECT_EQ(parts, threads);
        ++runs[part];  // each part owns its slot
      });
      // Every part has finished when run returns, so the counts are exact here.
      for (int part = 0; part < threads; ++part) ASSERT_EQ(runs[part], round + 1) << "part " << part;
    }
  }
}

TEST(ThreadPool, PartZeroRunsOnTheCallingThread) {
  ThreadPool pool(2);
  std::thread::id part0;
  pool.run([&](int part, int) {
    if (part == 0) part0 = std::this_thread::get_id();
  });
  EXPECT_EQ(part0, std::this_thread::get_id());
}

TEST(ThreadPool, WakesWorkersThatWentToSleep) {
  ThreadPool pool(2, std::chrono::microseconds(50));
  std::atomic<int> total{0};
  for (int round = 0; round < 5; ++round) {
    // Long enough for the worker to stop spinning and block.
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    pool.run([&](int part, int) { total += part + 1; });
  }
  EXPECT_EQ(total.load(), 5 * 3);
}

TEST(ThreadPool, AnIdleWorkerSpinsForItsIdleSpinThenBlocks) {
  ThreadPool blocking(2, std::chrono::microseconds(50));
  ThreadPool spinning(2, std::chrono::seconds(30));
  blocking.run([](int, int) {});
  spinning.run([](int, int) {});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);  // a loaded machine
  while (blocking.blocked_workers() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(blocking.blocked_workers(), 1) << "blocked once its 50 us were up";
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // which the other's worker is too, at 50 us
  EXPECT_EQ(spinning.blocked_workers(), 0) << "still spinning, within its 30 s";
  std::atomic<int> total{0};
  spinning.run([&](int part, int) { total += part + 1; });
  blocking.run([&](int part, int) { total += part + 1; });
  EXPECT_EQ(total.load(), 6) << "both take the next task";
}

TEST(ThreadPool, RestBlocksTheIdleWorkersAtOnceAndTheNextRunWakesThem) {
  ThreadPool pool(3, std::chrono::seconds(30));
  std::atomic<int> total{0};
  for (int round = 0; round < 3; ++round) {
    pool.run([&](int part, int) { total += part + 1; });
    pool.rest();  // right as run returns: a worker still on its way back to idle sees it too
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);  // a loaded machine
    while (pool.blocked_workers() < 2 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ASSERT_EQ(pool.blocked_workers(), 2) << "round " << round << ": both blocked, well within their 30 s spin";
  }
  pool.run([&](int part, int) { total += part + 1; });
  EXPECT_EQ(total.load(), 4 * 6) << "every round's parts ran, woken from their rest";
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(pool.blocked_workers(), 0) << "with no rest since, they spin";
}

TEST(ThreadPool, RefusesFewerThanOneThread) {
  EXPECT_THROW(ThreadPool(0), std::invalid_argument);
  EXPECT_THROW(ThreadPool(-2), std::invalid_argument);
}

TEST(ThreadPool, SplitCoversTheRangeOnGrainBoundaries) {
  for (Eigen::Index n : {0, 1, 15, 16, 17, 256, 1000}) {
    for (int parts : {1, 2, 3, 7}) {
      Eigen::Index next = 0;
      for (int part = 0; part < parts; ++part) {
        const Range r = split(n, 16, part, parts);
        EXPECT_EQ(r.begin, next) << "n=" << n << " parts=" << parts;
        EXPECT_TRUE(r.begin % 16 == 0 || r.begin == n);
        EXPECT_LE(r.begin, r.end);
        next = r.end;
      }
      EXPECT_EQ(next, n);
    }
  }
  // Near-equal shares.
  EXPECT_EQ(split(256, 16, 0, 2).size(), 128);
  EXPECT_EQ(split(256, 16, 1, 2).size(), 128);
}

}  // namespace
}  // namespace es::nn
