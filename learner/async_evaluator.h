#pragma once
// Evaluations on a thread of their own, so the learner keeps training while one runs: submit() hands over a copy
// of the acting weights, and finished results are collected on the learner's thread with poll(), so eval.csv is
// written by one thread only. The thread owns its env and Policy; each evaluation is the paper's protocol
// (evaluator.h). At most one evaluation waits while another runs: a newer request replaces a waiting one, so a
// slow evaluation cannot pile up work behind the training it follows. An evaluation that throws (the env refusing
// an action, say) is rethrown on the learner's thread by the next poll() or finish(), and nothing runs after it.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <thread>
#include <vector>

#include "common/env/env.h"
#include "common/policy.h"
#include "learner/evaluator.h"

namespace es {

struct EvalDone {
  EvalResult result;
  int64_t env_steps = 0;  // when the weights were submitted
  int64_t updates = 0;
};

class AsyncEvaluator {
 public:
  AsyncEvaluator(std::unique_ptr<env::Env> env, Policy policy, int episodes, uint64_t seed);
  // Lets the running evaluation finish; a waiting one is dropped.
  ~AsyncEvaluator();

  void submit(std::span<const float> params, int64_t env_steps, int64_t updates);
  // A finished evaluation, oldest first; never blocks. Throws what an evaluation threw.
  std::optional<EvalDone> poll();
  // Waits until nothing is waiting or running, then returns what poll() would have, in order.
  std::vector<EvalDone> finish();
  // Requests replaced by a newer one before they started.
  int64_t skipped() const;

 private:
  struct Request {
    std::vector<float> params;
    int64_t env_steps, updates;
  };
  void run();

  std::unique_ptr<env::Env> env_;
  Policy policy_;
  int episodes_;
  uint64_t seed_;

  mutable std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::optional<Request> waiting_;
  bool running_ = false;
  bool quit_ = false;
  int64_t skipped_ = 0;
  std::deque<EvalDone> done_;
  std::exception_ptr error_;  // what an evaluation threw; the thread stops taking requests after it
  std::thread thread_;  // last: started once everything it uses exists
};

}  // namespace es
