#include "learner/async_evaluator.h"

namespace es {

AsyncEvaluator::AsyncEvaluator(std::unique_ptr<env::Env> env, Policy policy, int episodes, uint64_t seed)
    : env_(std::move(env)), policy_(std::move(policy)), episodes_(episodes), seed_(seed), thread_([this] { run(); }) {}

AsyncEvaluator::~AsyncEvaluator() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void AsyncEvaluator::submit(std::span<const float> params, int64_t env_steps, int64_t updates) {
  {
    std::lock_guard lock(mutex_);
    if (waiting_) ++skipped_;
    waiting_ = Request{{params.begin(), params.end()}, env_steps, updates};
  }
  wake_.notify_all();
}

std::optional<EvalDone> AsyncEvaluator::poll() {
  std::lock_guard lock(mutex_);
  if (error_) std::rethrow_exception(error_);
  if (done_.empty()) return std::nullopt;
  EvalDone d = done_.front();
  done_.pop_front();
  return d;
}

std::vector<EvalDone> AsyncEvaluator::finish() {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [&] { return error_ || (!waiting_ && !running_); });
  if (error_) std::rethrow_exception(error_);
  std::vector<EvalDone> all(done_.begin(), done_.end());
  done_.clear();
  return all;
}

int64_t AsyncEvaluator::skipped() const {
  std::lock_guard lock(mutex_);
  return skipped_;
}

void AsyncEvaluator::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return quit_ || waiting_; });
    if (quit_) return;
    Request request = std::move(*waiting_);
    waiting_.reset();
    running_ = true;
    lock.unlock();
    std::optional<EvalResult> result;
    std::exception_ptr error;
    try {
      policy_.set_params(request.params);
      result = evaluate(*env_, policy_, episodes_, seed_);
    } catch (...) {
      error = std::current_exception();  // an exception leaving this thread would end the process unexplained
    }
    lock.lock();
    running_ = false;
    if (error) {
      error_ = error;
      idle_.notify_all();
      return;
    }
    done_.push_back({*result, request.env_steps, request.updates});
    idle_.notify_all();
  }
}

}  // namespace es
