#pragma once
// A fixed team of threads that runs one task at a time, split into parts: what the learner uses to spread each
// layer's products over the cores. Workers spin for a while between tasks (a layer's products come microseconds
// apart) and then block, so an idle learner costs no CPU. Nothing allocates after construction.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace es::nn {

class ThreadPool {
 public:
  // How long an idle worker spins for the next task by default: longer than the gaps between one update's
  // products, shorter than an env step, so that a learner waiting for data does not hold a core.
  static constexpr std::chrono::microseconds kDefaultIdleSpin{50};

  // threads - 1 workers join the calling thread; threads must be at least 1 (1: everything runs inline). An idle
  // worker spins for idle_spin before it blocks.
  explicit ThreadPool(int threads, std::chrono::microseconds idle_spin = kDefaultIdleSpin);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Workers blocked now, waiting for a task: those idle past their spin.
  int blocked_workers() const { return sleepers_.load(); }

  // Calls task(part, size()) for every part in [0, size()) — part 0 on the calling thread — and returns once all
  // have finished. The task must not throw. Not reentrant: one caller at a time, and tasks must not call run.
  template <typename Task>
  void run(Task&& task) {
    if (workers_.empty()) {
      task(0, 1);
      return;
    }
    using T = std::remove_reference_t<Task>;
    dispatch(const_cast<void*>(static_cast<const void*>(&task)),
             [](void* t, int part, int parts) { (*static_cast<T*>(t))(part, parts); });
  }

 private:
  using Call = void (*)(void*, int, int);
  void dispatch(void* task, Call call);
  void worker(int part);

  std::chrono::microseconds idle_spin_;
  std::vector<std::thread> workers_;
  void* task_ = nullptr;
  Call call_ = nullptr;
  // Bumped once per task; workers run the task when it changes. A negative value tells them to exit.
  std::atomic<int64_t> generation_{0};
  std::atomic<int> finished_{0};
  std::atomic<int> sleepers_{0};
  std::mutex mutex_;
  std::condition_variable wake_;
};

// The part-th of `parts` near-equal shares of [0, n), with both ends on multiples of `grain` (the last ends at n),
// so that how work is split never changes which vector lanes an element is computed in.
struct Range {
  Eigen::Index begin = 0, end = 0;
  Eigen::Index size() const { return end - begin; }
};
Range split(Eigen::Index n, Eigen::Index grain, int part, int parts);

}  // namespace es::nn
