#include "common/nn/thread_pool.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>

namespace es::nn {
namespace {

// Pauses the caller spins through, waiting for the workers, before it starts yielding its core to them; and how
// often a spinning worker yields. Both only matter when the machine has fewer free cores than the pool has threads
// (two threads on one core: 13% faster than without the worker's yields, no change on two free cores).
constexpr int kSpinsBeforeYield = 1 << 10;
constexpr int kSpinsPerWorkerYield = 1 << 10;

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

}  // namespace

ThreadPool::ThreadPool(int threads, std::chrono::microseconds idle_spin) : idle_spin_(idle_spin) {
  if (threads < 1)
    throw std::invalid_argument("thread pool: threads must be at least 1, got " + std::to_string(threads));
  workers_.reserve(static_cast<size_t>(threads - 1));
  for (int part = 1; part < threads; ++part) workers_.emplace_back([this, part] { worker(part); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mutex_);
    generation_.store(-1);
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::dispatch(void* task, Call call) {
  task_ = task;
  call_ = call;
  finished_.store(0, std::memory_order_relaxed);
  generation_.fetch_add(1);  // seq_cst: publishes the task, and orders against a worker about to sleep
  if (sleepers_.load() > 0) {
    // Taking the mutex once closes the gap between a worker's last check and its wait.
    { std::lock_guard lock(mutex_); }
    wake_.notify_all();
  }
  call(task, 0, size());
  const int workers = static_cast<int>(workers_.size());
  for (int spins = 0; finished_.load(std::memory_order_acquire) != workers; ++spins) {
    if (spins < kSpinsBeforeYield) {
      cpu_relax();
    } else {
      std::this_thread::yield();
    }
  }
}

void ThreadPool::worker(int part) {
  int64_t seen = 0;
  int64_t rests = rests_.load(std::memory_order_acquire);
  for (;;) {
    const auto spin_until = std::chrono::steady_clock::now() + idle_spin_;
    int64_t g = generation_.load(std::memory_order_acquire);
    for (int spins = 0; g == seen; ++spins) {
      if (spins % kSpinsPerWorkerYield == kSpinsPerWorkerYield - 1) std::this_thread::yield();
      if (rests_.load(std::memory_order_acquire) != rests ||
          ((spins & 255) == 255 && std::chrono::steady_clock::now() > spin_until)) {
        std::unique_lock lock(mutex_);
        sleepers_.fetch_add(1);
        wake_.wait(lock, [&] { return generation_.load() != seen; });
        sleepers_.fetch_sub(1);
      } else {
        cpu_relax();
      }
      g = generation_.load(std::memory_order_acquire);
    }
    if (g < 0) return;
    seen = g;
    call_(task_, part, size());
    rests = rests_.load(std::memory_order_relaxed);  // before finishing: a rest() once run() returns is seen
    finished_.fetch_add(1, std::memory_order_release);
  }
}

Range split(Eigen::Index n, Eigen::Index grain, int part, int parts) {
  const Eigen::Index units = (n + grain - 1) / grain;
  const Eigen::Index begin = units * part / parts * grain;
  const Eigen::Index end = units * (part + 1) / parts * grain;
  return {std::min(begin, n), std::min(end, n)};
}

}  // namespace es::nn
