#pragma once
// A fixed team of threads that runs one task at a time, split into parts: what the learner uses to spread each
// layer's products over the cores. Workers spin for a while between tasks (a layer's products come microseconds
// apart) and then block, or at once when the caller says it will wait (rest), so an idle learner costs no CPU.
// Nothing allocates after construction.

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
  // How long an idle worker spins for the next task by default: through the gaps between an update's products,
  // es-train's env step between updates (Hopper's ~0.15 ms, Humanoid's ~0.5) and the caller's preemptions by the
  // other processes on its cores, so the next task finds the worker awake rather than waits for its wake-up. On
  // 2 cores, es-train took 2.88 ms a step against 3.21 with a 50 us spin (14 alternating Hopper runs), and es-launch
  // made 1.9-3.7 % more updates (3 of 3 alternated pairs). A caller about to wait longer (for data) says rest().
  static constexpr std::chrono::microseconds kDefaultIdleSpin{2000};

  // threads - 1 workers join the calling thread; threads must be at least 1 (1: everything runs inline). An idle
  // worker spins for idle_spin before it blocks.
  explicit ThreadPool(int threads, std::chrono::microseconds idle_spin = kDefaultIdleSpin);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Workers blocked now, waiting for a task: those idle past their spin, or told to rest.
  int blocked_workers() const { return sleepers_.load(); }
  // The caller is about to wait (for data) rather than run the next task: idle workers block now instead of
  // spinning out their idle_spin on cores that others may want. The next run() wakes them. Call between runs.
  void rest() { rests_.fetch_add(1, std::memory_order_release); }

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
  std::atomic<int64_t> rests_{0};  // bumped by each rest()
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
