// reset() and step() must not touch the heap: counts C++ allocations (by replacing operator new for this test
// binary) and MuJoCo's own (through its user allocator hook) while an env runs.

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <new>

#include "common/env/env.h"
#include "tests/env/test_util.h"

namespace {

std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

void* counted_malloc(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}

// MuJoCo expects 64-byte aligned blocks from its allocator.
void* counted_mujoco_malloc(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::aligned_alloc(64, (size + 63) / 64 * 64);
}

}  // namespace

void* operator new(std::size_t size) {
  if (void* p = counted_malloc(size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace es::env {
namespace {

TEST(EnvNoAlloc, ResetAndStepDoNotAllocate) {
  auto env = make_env("Hopper-v2");
  Rng rng(17), actions(18);
  std::array<double, 11> obs;
  std::array<double, 3> a;
  env->reset(rng, obs);

  g_allocations = 0;
  g_counting = true;
  mju_user_malloc = counted_mujoco_malloc;
  int episodes = 0;
  for (int t = 0; t < 3000; ++t) {
    for (double& x : a) x = actions.uniform(-1, 1);
    const StepResult r = env->step(a, obs);
    if (r.terminated || r.truncated) {
      env->reset(rng, obs);
      ++episodes;
    }
  }
  // Restored before anything MuJoCo allocated earlier is freed with the default free.
  mju_user_malloc = nullptr;
  g_counting = false;

  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_GT(episodes, 0) << "resets should have been exercised";
}

}  // namespace
}  // namespace es::env
