// reset() and step() must not touch the heap: counts C++ allocations (by replacing operator new for this test
// binary) and MuJoCo's own (through its user allocator hook) while an env runs.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <array>
#include <new>
#include <span>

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
  for (const char* id : {"Hopper-v2", "Walker2d-v2", "HalfCheetah-v2", "Ant-v2", "Humanoid-v2", "HumanoidStandup-v2"}) {
    for (bool contact_forces : {false, true}) {
      auto env = make_env(id, testing::contact_options(contact_forces));
      // Fixed-size buffers, big enough for every task: the test itself must not allocate either.
      std::array<double, 376> obs_buffer;
      std::array<double, 17> action_buffer;
      const std::span<double> obs(obs_buffer.data(), env->spec().obs_dim);
      const std::span<double> a(action_buffer.data(), env->spec().act_dim);
      Rng rng(17), actions(18);
      env->reset(rng, obs);

      g_allocations = 0;
      g_counting = true;
      mju_user_malloc = counted_mujoco_malloc;
      int episodes = 0;
      for (int t = 0; t < 1500; ++t) {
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

      EXPECT_EQ(g_allocations.load(), 0) << id << (contact_forces ? " with contact forces" : "");
      EXPECT_GT(episodes, 0) << id << ": resets should have been exercised";
    }
  }
}

}  // namespace
}  // namespace es::env
